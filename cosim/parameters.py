"""The one map from the scenario to the FMUs: which scenario numbers become which FMU variables,
in which unit.

Two readers, one table:

- the master (:func:`plant_parameters`, :func:`controller_parameters`) sets the values at run
  time;
- the build (``fmu_src/tools/gen_scenario_header.py``, through :func:`c_header`) writes them as
  the FMUs' C start values, so that an FMU run by another master with no parameters set gives
  the same answer.

A parameter is added here, once, and converted here, once: the table's values are SI (angles in
rad) and the C code converts nothing. This module uses the standard library only, because the
build loads it by file path with CMake's Python.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Container, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any

PLANT = "space_robot_plant"
RAC = "rac_controller"
TORQUE_OPTIMAL = "torque_optimal_controller"
CONTROLLERS = (RAC, TORQUE_OPTIMAL)

_RAD_PER_DEG = math.pi / 180.0


class Conversion(Enum):
    """How a scenario number becomes the FMU variable's (SI) value."""

    NONE = "none"
    DEG_TO_RAD = "deg -> rad"

    def apply(self, value: float) -> float:
        return value * _RAD_PER_DEG if self is Conversion.DEG_TO_RAD else value


class Role(Enum):
    """What the FMU does with the value."""

    PARAMETER = "parameter"  # the master sets it (on a controller: when the FMU has it)
    START = "start"          # the FMU's start value only: an input the plant drives from the
                             # first step on, or a default the phase's own value replaces


@dataclass(frozen=True)
class Target:
    """An FMU variable that takes an entry's value (a vector's elements are ``name[1..n]``)."""

    fmus: tuple[str, ...]  # model identifiers of this package's FMUs that have the variable
    variable: str
    role: Role = Role.PARAMETER


@dataclass(frozen=True)
class Entry:
    """One scenario quantity, the unit it has in the FMUs and the variables that take it."""

    name: str                     # C: the field of scn_defaults and the macro SCN_<NAME>
    keys: tuple[str, ...]         # scenario keys ("section.key"), concatenated in this order
    unit: str                     # unit of the FMU variables
    targets: tuple[Target, ...]   # () : a C default only (see doc)
    doc: str
    convert: Conversion = Conversion.NONE
    scalar: bool = False          # one number (a variable ``name``), not a vector
    boolean: bool = False         # a switch (scalar): its variables are Booleans, C 0.0 / 1.0
    default: bool | float | None = None  # the value of an optional key (None: required)

    def values(self, data: Mapping[str, Any]) -> list[float]:
        """The entry's values (SI) from a scenario's data (sections of keys; an optional key
        that is missing has its default)."""
        raw: list[Any] = []
        for dotted in self.keys:
            section, key = dotted.split(".", 1)
            value = data.get(section, {}).get(key, self.default) if self.default is not None \
                else data[section][key]
            raw.extend(value if isinstance(value, list) else [value])
        return [self.convert.apply(float(v)) for v in raw]

    def assignments(self, variable: str, data: Mapping[str, Any]) -> dict[str, float | bool]:
        """``variable`` (scalar) or ``variable[1..n]`` -> value (a bool for a switch)."""
        values = self.values(data)
        if self.boolean:
            return {variable: values[0] != 0.0}
        if self.scalar:
            return {variable: values[0]}
        return {f"{variable}[{i + 1}]": v for i, v in enumerate(values)}


_PLANT = (PLANT,)
_START = Role.START

TABLE: tuple[Entry, ...] = (
    Entry("q_start", ("initial.arm1_q_deg", "initial.arm2_q_deg", "initial.rw_q_deg"), "rad",
          (Target(_PLANT, "q_start"), Target(CONTROLLERS, "q", _START)),
          "Joint angles at the start, eq. (24) order: arm 1, arm 2, reaction wheels",
          Conversion.DEG_TO_RAD),
    Entry("base_position", ("initial.base_position",), "m",
          (Target(_PLANT, "base.r_start"), Target(CONTROLLERS, "base.r", _START)),
          "Base position at the start, inertial frame"),
    Entry("base_quat_wxyz", ("initial.base_orientation_quaternion_wxyz",), "1",
          (Target(_PLANT, "base.quat_start"), Target(CONTROLLERS, "base.quat", _START)),
          "Base orientation at the start, unit quaternion (w, x, y, z)"),
    Entry("target_mass", ("target.mass",), "kg",
          (Target(_PLANT, "target.mass"), Target((TORQUE_OPTIMAL,), "target.mass")),
          "Target box mass", scalar=True),
    Entry("target_size", ("target.size",), "m",
          (Target(_PLANT, "target.size"), Target((TORQUE_OPTIMAL,), "target.size")),
          "Target box edge lengths along its x, y, z axes"),
    Entry("target_center", ("target.center",), "m",
          (Target(_PLANT, "target.r_start"), Target(CONTROLLERS, "target.r", _START)),
          "Target centre at the start, inertial frame"),
    Entry("target_quat_wxyz", ("target.orientation_quaternion_wxyz",), "1",
          (Target(_PLANT, "target.quat_start"), Target(CONTROLLERS, "target.quat", _START)),
          "Target orientation at the start, unit quaternion (w, x, y, z)"),
    Entry("grasp_point_arm1", ("target.grasp_point_arm1",), "m",
          (Target(_PLANT, "grasp1.r_start"), Target(CONTROLLERS, "grasp1.r", _START),
           Target(CONTROLLERS, "goal1.r", _START)),
          "Arm 1's grasp point on the target at the start, inertial frame (a controller's goal "
          "is set from the plant's grasp1.r when its phase starts)"),
    Entry("grasp_point_arm2", ("target.grasp_point_arm2",), "m",
          (Target(_PLANT, "grasp2.r_start"), Target(CONTROLLERS, "grasp2.r", _START),
           Target(CONTROLLERS, "goal2.r", _START)),
          "Arm 2's grasp point on the target at the start, inertial frame (goal2.r as goal1.r)"),
    Entry("kp", ("control.kp",), "1/s2", (Target(CONTROLLERS, "kp"),),
          "Proportional feedback gain on every task", scalar=True),
    Entry("kd", ("control.kd",), "1/s", (Target(CONTROLLERS, "kd"),),
          "Derivative feedback gain on every task", scalar=True),
    Entry("individual_duration", ("path.individual_duration",), "s",
          (Target((RAC,), "duration", _START),),
          "Path duration of eq. (25) control (the master sets `duration` from the phase)",
          scalar=True),
    Entry("phase1_duration", ("path.phase1_duration",), "s", (),
          "Path duration of the torque-optimal controller in phase 1 when its `duration` is 0",
          scalar=True),
    Entry("phase2_duration", ("path.phase2_duration",), "s", (),
          "Path duration of the torque-optimal controller in phase 2 when its `duration` is 0",
          scalar=True),
    Entry("period", ("control.period",), "s", (),
          "Controller sample time: the communication step size of every FMU's DefaultExperiment",
          scalar=True),
    Entry("saturate", ("control.saturate",), "1", (Target(_PLANT, "actuator.saturate"),),
          "Whether the plant clips each torque to +-its joint's URDF effort limit (cosim run "
          "--saturate); optional, false by default", scalar=True, boolean=True, default=False),
)

#: Optional scenario keys ("section.key") and their values when a scenario leaves them out.
OPTIONAL: dict[str, bool | float] = {k: e.default for e in TABLE if e.default is not None
                                     for k in e.keys}

#: A controller's parameter that the master sets from the phase (its duration, s).
PHASE_DURATION = "duration"
#: A controller's parameters that the master sets from the plant's outputs when the phase
#: starts: each hand's goal is where its grasp point is now.
FROM_PLANT_OUTPUTS: dict[str, str] = {
    f"goal{g}.r[{c}]": f"grasp{g}.r[{c}]" for g in (1, 2) for c in (1, 2, 3)
}


def _assignments(data: Mapping[str, Any],
                 keep: Callable[[Target], bool]) -> dict[str, float | bool]:
    out: dict[str, float | bool] = {}
    for entry in TABLE:
        for target in entry.targets:
            if target.role is Role.PARAMETER and keep(target):
                out.update(entry.assignments(target.variable, data))
    return out


def plant_parameters(data: Mapping[str, Any]) -> dict[str, float | bool]:
    """The plant FMU's parameters (SI) from a scenario's data."""
    return _assignments(data, lambda t: PLANT in t.fmus)


def controller_parameters(data: Mapping[str, Any], duration: float,
                          plant_outputs: Mapping[str, float],
                          has: Container[str]) -> dict[str, float | bool]:
    """A controller's parameters from the scenario, its phase's duration and the plant outputs
    at the phase start; only those the controller FMU has (``has``: its variable names)."""
    params = _assignments(data, lambda t: any(f in CONTROLLERS for f in t.fmus))
    params[PHASE_DURATION] = float(duration)
    params.update({name: plant_outputs[src] for name, src in FROM_PLANT_OUTPUTS.items()
                   if src in plant_outputs})
    return {k: v for k, v in params.items() if k in has}


# ---- the C header the build writes ----------------------------------------------------------

def _c_value(entry: Entry, data: Mapping[str, Any]) -> str:
    values = entry.values(data)
    if entry.scalar:
        return repr(values[0])
    return "{" + ", ".join(repr(v) for v in values) + "}"


def c_header(data: Mapping[str, Any], source: str) -> str:
    """``scenario_defaults.h``: a macro ``SCN_<NAME>`` per entry (SI values, Python's repr of the
    same doubles the master sets), ``SCN_Q_START_N``, and one initialised struct ``SCN_DEFAULTS``
    that every FMU copies its start values from."""
    fields: list[str] = []
    lines = [
        f"/* Generated at build time by fmu_src/tools/gen_scenario_header.py from {source}",
        " * and the table of cosim/parameters.py; do not edit. SI units (angles in rad). */",
        "#ifndef SCENARIO_DEFAULTS_H",
        "#define SCENARIO_DEFAULTS_H",
    ]
    for entry in TABLE:
        macro = f"SCN_{entry.name.upper()}"
        fields.append(f"  /* {entry.doc} ({entry.unit}) */")
        if entry.scalar:
            fields.append(f"  double {entry.name};")
        else:
            lines.append(f"#define {macro}_N {len(entry.values(data))}")
            fields.append(f"  double {entry.name}[{macro}_N];")
        lines.append(f"#define {macro} {_c_value(entry, data)}")
    lines += [
        "",
        "/* The scenario's start values, one field per entry of the table. */",
        "typedef struct {", *fields, "} scn_defaults;",
        "static const scn_defaults SCN_DEFAULTS = {"
        + ", ".join(f"SCN_{e.name.upper()}" for e in TABLE) + "};",
        "#endif",
    ]
    return "\n".join(lines) + "\n"
