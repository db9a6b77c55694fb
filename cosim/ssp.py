"""A scenario's phase as an SSP 1.0 archive (``cosim export-ssp``; :mod:`cosim.ssp_run` runs
one).

The archive holds ``SystemStructure.ssd`` with two FMU components, ``plant`` and
``controller``, their FMUs under ``resources/``, one ``.ssv`` parameter set per component, the
connections by variable name (every controller input from the plant output of its name, every
plant Real input ``tau[...]`` from the controller) and a ``DefaultExperiment`` with the phase's
start and stop time; the master's step (the scenario's period) is this package's annotation
(:mod:`cosim.ssd`). The parameter values are those the master sets, computed by the master's
own code: the plant's from :mod:`cosim.parameters`, the controller's by
:func:`cosim.master.controller_start_parameters` (the table's, the phase's duration, the goals
from the plant's outputs at the phase start, then the phase's own parameters and ``--param``).

Phase N > 1 starts where the scenario's run is at the end of phase N - 1: the scenario is run
up to there, after that phase's events, and the plant's start values ``X_start`` are its
outputs ``X`` then. The plant cannot start "already captured" (its start values describe a free
target), so when the target is held at that point the plant's ``grasp`` input starts true: the
plant re-attaches the target, which already moves with hand 1, at the start time (a capture
with no impulse up to round-off). Quantities the plant accumulates (``E_abs``, ``work``,
``tau_sq_int``, ``KE_lost``, ``solver.*``) start from zero, and a phase's ``until`` condition
is not part of the SSD (SSP has no stop condition): it runs the phase's full duration.
"""

from __future__ import annotations

import dataclasses
import os
import re
import tempfile
import zipfile
from collections.abc import Container, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim import __version__
from cosim.fmu import FmuError, FmuInstance, LoadedFmu
from cosim.master import (
    FmuCache,
    PhasePlan,
    RunError,
    check_connection,
    controller_start_parameters,
    plan,
    run,
    variable_unit,
)
from cosim.results import replace_atomic
from cosim.scenario import Phase, Scenario
from cosim.ssd import (
    BASE_UNITS,
    SSD_FILE,
    TYPES,
    Component,
    Connection,
    Connector,
    Parameter,
    SspError,
    System,
    Value,
    ssd_xml,
    ssv_xml,
)

PLANT, CONTROLLER = "plant", "controller"   # the components' names
_START = re.compile(r"^(?P<base>.+)_start(?P<index>\[\d+\])?$")


def state_start_values(plant: LoadedFmu, row: Mapping[str, float]) -> dict[str, float]:
    """The plant's start parameters ``X_start[i]`` from its outputs ``X[i]`` (a result row)."""
    out: dict[str, float] = {}
    for name in plant.names("parameter"):
        m = _START.match(name)
        if m is None:
            continue
        source = m["base"] + (m["index"] or "")
        if source not in row:
            raise FmuError(f"{plant.path.name}: start value '{name}' has no output '{source}' "
                           "to take the state from")
        out[name] = float(row[source])
    return out


def _plant_start(scenario: Scenario, run_name: str, phase: int, plant_f: LoadedFmu,
                 run_kwargs: dict[str, Any]) -> tuple[float, dict[str, Value]]:
    """The phase's start time and the plant's parameters then (phase > 1: the scenario run up to
    the end of the previous phase, after its events)."""
    values: dict[str, Value] = dict(scenario.plant_parameters())
    if phase == 1:
        return 0.0, values
    before = dataclasses.replace(scenario, runs={run_name: scenario.runs[run_name][:phase - 1]})
    try:  # the FMUs were validated (if at all) when the phases were planned
        end = run(before, run_name, progress=False, validate=False, **run_kwargs).table.iloc[-1]
    except RunError as e:
        raise SspError(f"the run up to phase {phase} failed: {e}") from None
    values.update(state_start_values(plant_f, end))
    values["grasp"] = bool(end["grasp"])
    return float(end["time"]), values


def _controller_start(scenario: Scenario, plan: PhasePlan, plant_f: LoadedFmu,
                      plant_values: Mapping[str, Value], t0: float) -> dict[str, Value]:
    """The controller's parameters as the master sets them: from the plant's outputs after it
    is initialised with ``plant_values`` at ``t0``."""
    plant = FmuInstance(plant_f, PLANT)
    try:
        plant.initialize(start_time=t0, parameters=plant_values)
        names = plant_f.names("output")
        y = np.array(plant.get(plant.real_vector(names)))
    finally:
        plant.close()
    return controller_start_parameters(scenario, plan, y, {n: i for i, n in enumerate(names)})


def _connectors(fmu: LoadedFmu, inputs: Container[str]) -> list[Connector]:
    """Every output of the FMU and the given inputs, in description order."""
    return [Connector(v.name, v.causality, v.type if v.type in TYPES else None, variable_unit(v))
            for v in fmu.model_description.modelVariables
            if v.causality == "output" or (v.causality == "input" and v.name in inputs)]


def _parameters(fmu: LoadedFmu, values: Mapping[str, Value]) -> list[Parameter]:
    out = []
    for name, value in values.items():
        v = fmu.variables[name]
        if v.type not in TYPES:
            raise FmuError(f"{fmu.path.name}: parameter '{name}' is {v.type}, not one of {TYPES}")
        out.append(Parameter(name, v.type, value, variable_unit(v)))
    return out


def _unit_definitions(fmus: Iterable[LoadedFmu]) -> dict[str, dict[str, float]]:
    """The FMUs' unit definitions (the first of each name) as SSP BaseUnit attributes."""
    out: dict[str, dict[str, float]] = {}
    for f in fmus:
        for u in f.model_description.unitDefinitions:
            b = u.baseUnit
            if u.name in out or b is None:
                continue
            base = {k: float(getattr(b, k)) for k in BASE_UNITS if getattr(b, k)}
            base.update({k: float(getattr(b, k)) for k, one in (("factor", 1.0), ("offset", 0.0))
                         if getattr(b, k) != one})
            out[u.name] = base
    return out


@dataclass
class Exported:
    """What :func:`export_ssp` wrote."""

    path: Path
    system: System
    plant: list[Parameter]
    controller: list[Parameter]
    notes: list[str]


def export_ssp(scenario: Scenario, run_name: str, out: str | Path, *, phase: int = 1,
               plant_fmu: str | Path | None = None,
               controllers: dict[int, str | Path] | None = None,
               phase_parameters: dict[int, dict[str, Any]] | None = None,
               validate: bool = True) -> Exported:
    """Write phase ``phase`` (1-based) of a scenario's run as an SSP archive ``out``.
    ``plant_fmu``, ``controllers``, ``phase_parameters`` as for :func:`cosim.master.run`."""
    if run_name not in scenario.runs:
        raise KeyError(f"unknown run '{run_name}'; the scenario has {sorted(scenario.runs)}")
    phases = scenario.runs[run_name]
    if not 1 <= phase <= len(phases):
        raise ValueError(f"--phase {phase}: run '{run_name}' has phases 1..{len(phases)}")
    run_kwargs: dict[str, Any] = {"plant_fmu": plant_fmu, "controllers": controllers or {},
                                  "phase_parameters": phase_parameters or {}}
    cache = FmuCache(validate)
    try:
        planned = plan(scenario, run_name, cache, **run_kwargs)
        plant_f, phase_plan = planned.plant, planned.plans[phase - 1]
        t0, plant_values = _plant_start(scenario, run_name, phase, plant_f, run_kwargs)
        ctrl_values = _controller_start(scenario, phase_plan, plant_f, plant_values, t0)
        inputs, torques = check_connection(plant_f, phase_plan.fmu)
        files = {plant_f.path.resolve(): f"resources/{plant_f.path.name}",
                 phase_plan.path.resolve(): f"resources/{phase_plan.path.name}"}
        if len(set(files.values())) < 2:
            raise SspError(f"the plant and the controller FMU have the same file name "
                           f"{phase_plan.path.name}")
        ph = phase_plan.phase
        origin = scenario.path.name if scenario.path else "a scenario"
        system = System(
            name=run_name if len(phases) == 1 else f"{run_name}_{ph.name}",
            description=f"run '{run_name}' of {origin}, phase {phase} of {len(phases)} "
                        f"({ph.name}): {phase_plan.path.stem} for {ph.duration:g} s",
            components=[
                Component(PLANT, files[plant_f.path.resolve()], _connectors(plant_f, torques)),
                Component(CONTROLLER, files[phase_plan.path.resolve()],
                          _connectors(phase_plan.fmu, inputs)),
            ],
            connections=[Connection(PLANT, n, CONTROLLER, n) for n in inputs]
            + [Connection(CONTROLLER, n, PLANT, n) for n in torques],
            start_time=t0, stop_time=t0 + ph.duration, step_size=scenario.period,
            units=_unit_definitions([plant_f, phase_plan.fmu]),
            origin={"scenario": origin, "run": run_name, "phase": str(phase),
                    "phases": str(len(phases)), "phaseName": ph.name},
        )
        result = Exported(Path(out), system, _parameters(plant_f, plant_values),
                          _parameters(phase_plan.fmu, ctrl_values), _notes(phases, phase))
        _write_archive(result, files)
        return result
    finally:
        cache.cleanup()


def _notes(phases: list[Phase], phase: int) -> list[str]:
    ph, notes = phases[phase - 1], []
    if ph.until:
        notes.append(f"phase {phase} ends early when '{ph.until}' holds; the SSD runs its full "
                     f"duration ({ph.duration:g} s)")
    if phase > 1:
        notes.append(f"the plant starts from the state at the end of phase {phase - 1} (after "
                     "its events); its accumulated outputs (E_abs, work, KE_lost, ...) start "
                     "from 0")
    return notes


def _write_archive(exp: Exported, fmus: dict[Path, str]) -> None:
    """The SSP, written atomically (an existing file is replaced only when all is written)."""
    units = exp.system.units
    ssvs = {PLANT: "resources/plant.ssv", CONTROLLER: "resources/controller.ssv"}
    members: dict[str, bytes | Path] = {
        SSD_FILE: ssd_xml(exp.system, ssvs, f"space-robot-cosim {__version__}"),
        ssvs[PLANT]: ssv_xml(PLANT, exp.plant, units),
        ssvs[CONTROLLER]: ssv_xml(CONTROLLER, exp.controller, units),
        **{name: path for path, name in fmus.items()},
    }
    exp.path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{exp.path.name}.", suffix=".tmp", dir=exp.path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        with zipfile.ZipFile(tmp, "w") as zf:
            for name, content in members.items():
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                is_fmu = isinstance(content, Path)
                info.compress_type = zipfile.ZIP_STORED if is_fmu else zipfile.ZIP_DEFLATED
                zf.writestr(info, content.read_bytes() if is_fmu else content)
        replace_atomic(tmp, exp.path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
