"""Scenario files (TOML, ``paper_scenario.toml`` semantics) and the runs they define.

A scenario holds the robot, the initial state, the target, the path timing and the control
settings. Runs are sequences of phases; a scenario may define its own under ``[runs.NAME]``,
otherwise the two reference runs of the paper are derived from its ``[path]`` section:

- ``individual``: eq. (25) resolved acceleration control of both hands (Fig. 2);
- ``coordinated``: torque-optimal phase I, the grasp, then phase II (Figs. 3a, 3b).

Every key is checked: an unknown key, a wrong type or length, or a non-positive duration or
period is a :class:`ScenarioError` that names it. Every key is required except those of
:data:`cosim.parameters.OPTIONAL` (``control.saturate``), which have a default.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Container, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim import parameters


class ScenarioError(ValueError):
    """The scenario (file or override) is invalid; the message names the key."""


# section -> key -> (kind, length or None). kind: "float", "vec", "bool"
SCHEMA: dict[str, dict[str, tuple[str, int | None]]] = {
    "initial": {
        "arm1_q_deg": ("vec", 6), "arm2_q_deg": ("vec", 6), "rw_q_deg": ("vec", 3),
        "base_position": ("vec", 3), "base_orientation_quaternion_wxyz": ("vec", 4),
    },
    "target": {
        "mass": ("float", None), "size": ("vec", 3), "center": ("vec", 3),
        "orientation_quaternion_wxyz": ("vec", 4), "grasp_point_arm1": ("vec", 3),
        "grasp_point_arm2": ("vec", 3),
    },
    "path": {
        "individual_duration": ("float", None), "phase1_duration": ("float", None),
        "phase2_duration": ("float", None),
    },
    "control": {"period": ("float", None), "kp": ("float", None), "kd": ("float", None),
                "saturate": ("bool", None)},
}
POSITIVE = {"target.mass", "path.individual_duration", "path.phase1_duration",
            "path.phase2_duration", "control.period"}
NON_NEGATIVE = {"control.kp", "control.kd"}
PHASE_KEYS = {"name", "controller", "duration", "until", "tolerance", "parameters",
              "events_at_end"}
PREDICATES = {"hand1_at_goal", "hand2_at_goal"}
EVENTS = {"grasp", "release"}


@dataclass
class Phase:
    """One phase of a run: a controller FMU, its parameters and its end condition."""

    name: str
    controller: str            # a built FMU's identifier (e.g. "rac_controller") or a path
    duration: float            # s; the phase ends at the latest after this time
    until: str | None = None   # optional predicate that ends it earlier
    tolerance: float = 1e-4    # m and m/s, for the predicates
    parameters: dict[str, Any] = field(default_factory=dict)
    events_at_end: list[str] = field(default_factory=list)


@dataclass
class Scenario:
    path: Path | None
    data: dict[str, Any]
    runs: dict[str, list[Phase]]

    @property
    def robot(self) -> Path:
        base = self.path.parent if self.path else Path.cwd()
        return (base / self.data["robot"]).resolve()

    @property
    def period(self) -> float:
        return float(self.data["control"]["period"])

    @property
    def kp(self) -> float:
        return float(self.data["control"]["kp"])

    @property
    def target_size(self) -> list[float]:
        """Edge lengths of the target box along its x, y, z axes (m)."""
        return [float(v) for v in self.data["target"]["size"]]

    def get(self, dotted: str) -> Any:
        section, key = dotted.split(".", 1)
        return self.data[section][key]

    def plant_parameters(self) -> dict[str, float]:
        """Plant FMU parameters (SI), by the table of :mod:`cosim.parameters`."""
        return parameters.plant_parameters(self.data)

    def controller_parameters(self, phase: Phase, plant_outputs: Mapping[str, float],
                              has: Container[str]) -> dict[str, float]:
        """The parameters a controller FMU has of those the master sets (the table's, the
        phase's duration, the goals from the plant outputs at the phase start)."""
        return parameters.controller_parameters(self.data, phase.duration, plant_outputs, has)


def reference_runs(data: dict[str, Any]) -> dict[str, list[Phase]]:
    """The paper's two runs, timed by the scenario's [path] section."""
    path = data["path"]
    return {
        "individual": [
            Phase("individual", "rac_controller", float(path["individual_duration"])),
        ],
        "coordinated": [
            Phase("phase1", "torque_optimal_controller", float(path["phase1_duration"]),
                  parameters={"phase": 1}, events_at_end=["grasp"]),
            Phase("phase2", "torque_optimal_controller", float(path["phase2_duration"]),
                  parameters={"phase": 2}),
        ],
    }


def _check_value(dotted: str, value: Any, kind: str, length: int | None) -> Any:
    if kind == "bool":
        if not isinstance(value, bool):
            raise ScenarioError(f"{dotted} must be true or false, got {value!r}")
        return value
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"{dotted} must be a number, got {value!r}")
        value = float(value)
        if not np.isfinite(value):
            raise ScenarioError(f"{dotted} must be finite, got {value!r}")
        if dotted in POSITIVE and value <= 0:
            raise ScenarioError(f"{dotted} must be positive, got {value!r}")
        if dotted in NON_NEGATIVE and value < 0:
            raise ScenarioError(f"{dotted} must not be negative, got {value!r}")
        return value
    if kind == "vec":
        if not isinstance(value, list) or len(value) != length or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value
        ):
            raise ScenarioError(f"{dotted} must be a list of {length} numbers, got {value!r}")
        return [float(v) for v in value]
    return value


def _parse_phase(run: str, k: int, raw: Any) -> Phase:
    where = f"runs.{run}.phases[{k + 1}]"
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a table")
    unknown = set(raw) - PHASE_KEYS
    if unknown:
        raise ScenarioError(f"unknown key(s) {sorted(unknown)} in {where}; "
                            f"known: {sorted(PHASE_KEYS)}")
    for req in ("controller", "duration"):
        if req not in raw:
            raise ScenarioError(f"{where} needs '{req}'")
    duration = raw["duration"]
    if isinstance(duration, bool) or not isinstance(duration, int | float) or duration <= 0:
        raise ScenarioError(f"{where}.duration must be a positive number, got {duration!r}")
    until = raw.get("until")
    if until is not None and until not in PREDICATES:
        raise ScenarioError(f"{where}.until must be one of {sorted(PREDICATES)}, got {until!r}")
    events = list(raw.get("events_at_end", []))
    bad = [e for e in events if e not in EVENTS]
    if bad:
        raise ScenarioError(f"{where}.events_at_end: unknown event(s) {bad}; known: "
                            f"{sorted(EVENTS)}")
    if len(set(events)) != len(events) or {"grasp", "release"} <= set(events):
        raise ScenarioError(f"{where}.events_at_end: at most one of grasp and release")
    tol = raw.get("tolerance", 1e-4)
    if isinstance(tol, bool) or not isinstance(tol, int | float) or not tol > 0:
        raise ScenarioError(f"{where}.tolerance must be a positive number, got {tol!r}")
    params = raw.get("parameters", {})
    if not isinstance(params, dict):
        raise ScenarioError(f"{where}.parameters must be a table")
    return Phase(name=str(raw.get("name", f"phase{k + 1}")), controller=str(raw["controller"]),
                 duration=float(duration), until=until,
                 tolerance=float(tol), parameters=dict(params),
                 events_at_end=events)


def with_defaults(data: dict[str, Any]) -> dict[str, Any]:
    """A copy of the data with the optional keys it leaves out set to their defaults."""
    data = copy.deepcopy(data)
    for dotted, value in parameters.OPTIONAL.items():
        section, key = dotted.split(".", 1)
        sec = data.get(section)
        if isinstance(sec, dict):
            sec.setdefault(key, value)
    return data


def validate(data: dict[str, Any], path: Path | None = None) -> Scenario:
    """Check a scenario dictionary against the schema; returns the Scenario."""
    data = with_defaults(data)
    known_top = set(SCHEMA) | {"robot", "runs"}
    unknown = set(data) - known_top
    if unknown:
        raise ScenarioError(f"unknown key(s) {sorted(unknown)} at the top level; known: "
                            f"{sorted(known_top)}")
    if not isinstance(data.get("robot"), str):
        raise ScenarioError("robot must name a URDF file (relative to the scenario file)")
    for section, keys in SCHEMA.items():
        sec = data.get(section)
        if not isinstance(sec, dict):
            raise ScenarioError(f"missing section [{section}]")
        unknown = set(sec) - set(keys)
        if unknown:
            raise ScenarioError(
                f"unknown key(s) {sorted(f'{section}.{k}' for k in unknown)}; known in "
                f"[{section}]: {sorted(keys)}")
        for key, (kind, length) in keys.items():
            if key not in sec:
                raise ScenarioError(f"missing key {section}.{key}")
            sec[key] = _check_value(f"{section}.{key}", sec[key], kind, length)
    runs = reference_runs(data)
    if not isinstance(data.get("runs", {}), dict):
        raise ScenarioError("runs must be a table of [runs.NAME] tables")
    for name, raw in data.get("runs", {}).items():
        if not isinstance(raw, dict) or set(raw) - {"phases", "description"}:
            raise ScenarioError(f"runs.{name} must be a table with 'phases' (and 'description')")
        phases = raw.get("phases")
        if not isinstance(phases, list) or not phases:
            raise ScenarioError(f"runs.{name}.phases must be a non-empty array of tables")
        runs[name] = [_parse_phase(name, k, p) for k, p in enumerate(phases)]
        if runs[name][-1].events_at_end:
            raise ScenarioError(f"runs.{name}: events_at_end of the last phase would never act")
    scn = Scenario(path=path, data=data, runs=runs)
    if not scn.robot.exists():
        raise ScenarioError(f"robot file {scn.robot} does not exist")
    return scn


def toml_value(text: str) -> Any:
    """A value in TOML syntax (``1.0``, ``[1, 2]``, ``"x"``); anything else is a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_override(text: str) -> tuple[list[str], Any]:
    """``section.key=value`` (value in TOML syntax) -> (key path, value)."""
    if "=" not in text:
        raise ScenarioError(f"override {text!r} must look like section.key=value")
    key, value = text.split("=", 1)
    return key.strip().split("."), toml_value(value.strip())


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    data = copy.deepcopy(data)
    for text in overrides:
        keys, value = parse_override(text)
        node: Any = data
        for k in keys[:-1]:
            if isinstance(node, list):
                try:
                    node = node[int(k) - 1]
                    continue
                except (ValueError, IndexError):
                    raise ScenarioError(f"override {text!r}: no element {k}") from None
            if not isinstance(node, dict) or k not in node:
                raise ScenarioError(f"override {text!r}: unknown key '{k}'")
            node = node[k]
        if isinstance(node, dict):
            if keys[-1] not in node and not (len(keys) >= 2 and keys[-2] == "parameters"):
                raise ScenarioError(f"override {text!r}: unknown key '{'.'.join(keys)}'")
            node[keys[-1]] = value
        else:
            raise ScenarioError(f"override {text!r}: '{'.'.join(keys[:-1])}' is not a table")
    return data


def load(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Read and validate a scenario file, applying ``section.key=value`` overrides."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError(f"scenario file {path} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{path}: {e}") from None
    return validate(apply_overrides(with_defaults(data), overrides or []), path=path.resolve())
