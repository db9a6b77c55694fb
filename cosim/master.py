"""The co-simulation master: plant and controller FMUs connected by variable name.

Fixed step at the controller period with zero-order hold. Per period: read the plant outputs at
t, set the controller inputs (same names), step the controller over [t, t + h) (it samples its
inputs at t), pass its ``tau[...]`` to the plant and step the plant over [t, t + h). The torque
computed from the state at t therefore acts over the next period with no extra delay.

A run is a sequence of phases. At a boundary the master sends the plant the phase's events
(``grasp`` at the end of phase I), terminates and frees the old controller, instantiates the next
one with parameters from the scenario and from the current plant state, and goes on; the plant
instance runs through all phases.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from fmpy.validation import validate_fmu
from tqdm import tqdm

from cosim.fmu import FmuError, FmuInstance, LoadedFmu, load_fmu
from cosim.paths import fmu_dir
from cosim.scenario import Phase, Scenario


class ConnectionMismatchError(FmuError):
    """A controller FMU cannot be connected to the plant (names the variable)."""


class RunError(RuntimeError):
    """A run failed; ``result`` holds what was computed up to the failure."""

    def __init__(self, message: str, result: RunResult) -> None:
        super().__init__(message)
        self.result = result


@dataclass
class PhaseRecord:
    index: int
    name: str
    controller: str          # path of the FMU used
    t_start: float
    t_end: float = float("nan")
    row_start: int = 0
    row_end: int = 0         # exclusive: rows of [t_start, t_end)
    wall_time: float = 0.0
    fmu_time: float = 0.0
    steps: int = 0
    end_reason: str = ""


@dataclass
class RunResult:
    name: str
    table: pd.DataFrame
    phases: list[PhaseRecord]
    status: str = "ok"
    wall_time: float = 0.0
    fmu_time: float = 0.0
    steps: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def overhead_per_step(self) -> float:
        return (self.wall_time - self.fmu_time) / max(self.steps, 1)


def resolve_controller(spec: str | Path, directory: Path | None = None) -> Path:
    """A built FMU's identifier (``rac_controller``) or a path to an ``.fmu``."""
    s = str(spec)
    if s.endswith(".fmu") or "/" in s:
        path = Path(s)
    else:
        path = (directory or fmu_dir()) / f"{s}.fmu"
    if not path.exists():
        raise FileNotFoundError(f"controller FMU not found: {path}")
    return path


def _unit(v: Any) -> str | None:
    if v.unit is not None:
        return v.unit
    return v.declaredType.unit if v.declaredType is not None else None


def check_connection(plant: LoadedFmu, ctrl: LoadedFmu) -> tuple[list[str], list[str]]:
    """Inputs the controller reads (plant outputs) and the torques it writes (plant inputs).

    Raises ConnectionMismatchError naming the first variable that is missing, mis-typed or
    in another unit."""
    pv, cv = plant.variables, ctrl.variables
    name = ctrl.path.name
    inputs = ctrl.names("input", None)
    for n in inputs:
        c = cv[n]
        p = pv.get(n)
        if p is None or p.causality != "output":
            raise ConnectionMismatchError(f"{name}: input '{n}' has no plant output of that name")
        if c.type != p.type:
            raise ConnectionMismatchError(
                f"{name}: input '{n}' is {c.type}, the plant output {p.type}")
        if c.type != "Real":
            raise ConnectionMismatchError(
                f"{name}: input '{n}' is {c.type}; controller inputs must be Real")
        if _unit(c) != _unit(p):
            raise ConnectionMismatchError(
                f"{name}: input '{n}' is in '{_unit(c)}', the plant output in '{_unit(p)}'")
    torques = plant.names("input")
    for n in torques:
        c = cv.get(n)
        if c is None or c.causality != "output":
            raise ConnectionMismatchError(f"{name}: has no output '{n}' to drive the plant input")
        if c.type != "Real" or _unit(c) != _unit(pv[n]):
            raise ConnectionMismatchError(f"{name}: output '{n}' must be Real in '{_unit(pv[n])}', "
                                   f"is {c.type} in '{_unit(c)}'")
    return inputs, torques


class _FmuCache:
    """Load (and validate) each FMU file once per run."""

    def __init__(self, validate: bool) -> None:
        self.validate = validate
        self._loaded: dict[Path, LoadedFmu] = {}

    def get(self, path: Path) -> LoadedFmu:
        path = path.resolve()
        if path not in self._loaded:
            if self.validate:
                problems = validate_fmu(str(path))
                if problems:
                    raise FmuError(f"{path.name} does not validate: " + "; ".join(problems))
            self._loaded[path] = load_fmu(path)
        return self._loaded[path]

    def cleanup(self) -> None:
        for f in self._loaded.values():
            f.cleanup()


Predicate = Callable[[np.ndarray], bool]


def _predicate(name: str, tol: float, index: dict[str, int]) -> Predicate:
    k = name[4]  # "hand1_at_goal" -> "1"
    r = [index[f"hand{k}.r[{i}]"] for i in (1, 2, 3)]
    v = [index[f"hand{k}.v[{i}]"] for i in (1, 2, 3)]
    g = [index[f"grasp{k}.r[{i}]"] for i in (1, 2, 3)]

    def holds(y: np.ndarray) -> bool:
        return bool(np.linalg.norm(y[r] - y[g]) < tol and np.linalg.norm(y[v]) < tol)

    return holds


def run(
    scenario: Scenario,
    run_name: str,
    *,
    plant_fmu: str | Path | None = None,
    controllers: dict[int, str | Path] | None = None,
    phase_parameters: dict[int, dict[str, Any]] | None = None,
    progress: bool = True,
    validate: bool = True,
) -> RunResult:
    """Run one of the scenario's runs; returns the result table as a pandas DataFrame.

    controllers: phase index (1-based; 0 = every phase) -> FMU path or identifier that replaces
    the phase's controller. phase_parameters: phase index (0 = all) -> extra FMU parameters."""
    if run_name not in scenario.runs:
        raise KeyError(f"unknown run '{run_name}'; the scenario has {sorted(scenario.runs)}")
    phases: list[Phase] = scenario.runs[run_name]
    controllers = controllers or {}
    phase_parameters = phase_parameters or {}
    h = scenario.period
    cache = _FmuCache(validate)
    try:
        plant_file = Path(plant_fmu) if plant_fmu else fmu_dir() / "space_robot_plant.fmu"
        if not plant_file.exists():
            raise FileNotFoundError(f"plant FMU not found: {plant_file}")
        plant_f = cache.get(plant_file)
        _check_robot(plant_f, scenario)
        # Resolve and connect every phase's controller before anything runs.
        ctrl_files: list[Path] = []
        connections = []
        for i, ph in enumerate(phases, start=1):
            spec = controllers.get(i, controllers.get(0, ph.controller))
            path = resolve_controller(spec)
            ctrl_files.append(path)
            cf = cache.get(path)
            connections.append(check_connection(plant_f, cf))
            extra = {**ph.parameters, **phase_parameters.get(0, {}), **phase_parameters.get(i, {})}
            missing = [k for k in extra if k not in cf.variables]
            if missing:
                raise ConnectionMismatchError(f"{path.name}: phase {i} ({ph.name}) sets unknown "
                                       f"parameter(s) {missing}")
        return _simulate(scenario, run_name, phases, plant_f, ctrl_files, connections, cache,
                         h, phase_parameters, progress)
    finally:
        cache.cleanup()


def _check_robot(plant: LoadedFmu, scenario: Scenario) -> None:
    packed = plant.unzip_dir / "resources" / "robot.urdf"
    if packed.exists() and packed.read_bytes() != scenario.robot.read_bytes():
        raise FmuError(f"{plant.path.name} was built for another robot than {scenario.robot}; "
                       "rebuild the FMUs with -DDUALARM_ROBOT_URDF=<that file>")


def _simulate(scenario: Scenario, run_name: str, phases: list[Phase], plant_f: LoadedFmu,
              ctrl_files: list[Path], connections: list, cache: _FmuCache, h: float,
              phase_parameters: dict[int, dict[str, Any]], progress: bool) -> RunResult:
    steps = [max(1, int(round(ph.duration / h))) for ph in phases]
    n_rows = sum(steps) + 1
    plant = FmuInstance(plant_f, "plant")
    plant_outs = plant_f.names("output")
    index = {n: i for i, n in enumerate(plant_outs)}
    # outputs that depend directly on the torques (power): read again after tau is set, so that a
    # row holds the plant outputs that go with its own torque
    torque_set = set(connections[0][1])
    feedthrough = [u.variable.name for u in plant_f.model_description.outputs
                   if u.variable.type == "Real" and u.dependencies is not None
                   and any(d.name in torque_set for d in u.dependencies)]
    plant_bools = plant_f.names("output", "Boolean")
    # columns: time, phase, grasp command, plant outputs, torques, controller diagnostics
    torque_names = connections[0][1]
    diag_cols: list[str] = []
    diag_of_phase: list[list[str]] = []
    for path in ctrl_files:
        cf = cache.get(path)
        names = [n for n in cf.names("output") if n not in torque_names]
        diag_of_phase.append(names)
        for n in names:
            col = f"{path.stem}.{n}"
            if col not in diag_cols:
                diag_cols.append(col)
    n_fixed = 3 + len(plant_outs)
    bool0 = n_fixed
    tau0 = bool0 + len(plant_bools)
    diag0 = tau0 + len(torque_names)
    columns = ["time", "phase", "grasp", *plant_outs, *plant_bools, *torque_names, *diag_cols]
    ft_cols = np.array([3 + index[n] for n in feedthrough], dtype=np.intp)
    data = np.full((n_rows, len(columns)), np.nan)
    records: list[PhaseRecord] = []
    result = RunResult(run_name, pd.DataFrame(), records)
    t_run = time.perf_counter()
    fmu_time = 0.0
    row = 0
    grasp = 0.0
    ctrl: FmuInstance | None = None
    bar = tqdm(total=sum(steps), disable=not progress, desc=run_name, unit="step",
               mininterval=0.5, leave=False)
    try:
        plant.initialize(parameters=scenario.plant_parameters())
        pout = plant.real_vector(plant_outs)
        ptau = plant.real_vector(torque_names)
        pft = plant.real_vector(feedthrough)
        pbool = plant.bool_vector(plant_bools)
        t = 0.0
        for i, (ph, path) in enumerate(zip(phases, ctrl_files, strict=True), start=1):
            rec = PhaseRecord(i, ph.name, str(path), t_start=t, row_start=row)
            records.append(rec)
            t_phase = time.perf_counter()
            fmu_phase = 0.0
            y = plant.get(pout)
            ctrl = FmuInstance(cache.get(path), f"controller{i}")
            params = _controller_parameters(scenario, ph, ctrl, y, index, phase_parameters, i)
            ctrl.time = t
            ctrl.initialize(start_time=t, parameters=params)
            inputs, _ = connections[i - 1]
            cin = ctrl.real_vector(inputs)
            gather = np.array([index[n] for n in inputs], dtype=np.intp)
            cout = ctrl.real_vector(torque_names + diag_of_phase[i - 1])
            ntau = len(torque_names)
            dcols = np.array([diag0 + diag_cols.index(f"{path.stem}.{n}")
                              for n in diag_of_phase[i - 1]], dtype=np.intp)
            until = _predicate(ph.until, ph.tolerance, index) if ph.until else None
            rec.end_reason = "duration"
            for k in range(steps[i - 1]):
                y = plant.get(pout)
                if until is not None and k > 0 and until(y):
                    rec.end_reason = ph.until or ""
                    break
                t0 = time.perf_counter()
                ctrl.set(cin, y[gather])
                ctrl.step(h)
                u = ctrl.get(cout)
                plant.set(ptau, u[:ntau])
                r = data[row]
                r[3:n_fixed] = y
                if len(ft_cols):
                    r[ft_cols] = plant.get(pft)
                r[bool0:tau0] = plant.get_bool(pbool)
                plant.step(h)
                fmu_phase += time.perf_counter() - t0
                r[0] = t
                r[1] = i
                r[2] = grasp
                r[tau0:diag0] = u[:ntau]
                r[dcols] = u[ntau:]
                row += 1
                rec.steps += 1
                t = plant.time
                if k % 200 == 199:
                    bar.update(200)
            rec.t_end = t
            rec.row_end = row
            ctrl.close()
            ctrl = None
            for ev in ph.events_at_end:
                grasp = 1.0 if ev == "grasp" else 0.0
                plant.set_boolean("grasp", ev == "grasp")
            rec.wall_time = time.perf_counter() - t_phase
            rec.fmu_time = fmu_phase
            fmu_time += fmu_phase
        # final row: the state at the end
        r = data[row]
        r[0], r[1], r[2] = t, len(phases), grasp
        r[3:n_fixed] = plant.get(pout)
        r[bool0:tau0] = plant.get_bool(pbool)
        row += 1
    except Exception as e:
        result.status = f"failed: {e}"
        result.table = pd.DataFrame(data[:row], columns=columns)
        raise RunError(f"run '{run_name}' failed at t={t:.4f} s: {e}", result) from e
    finally:
        bar.close()
        if ctrl is not None:
            ctrl.close()
        plant.close()
        result.wall_time = time.perf_counter() - t_run
        result.fmu_time = fmu_time
        result.steps = sum(r.steps for r in records)
    result.table = pd.DataFrame(data[:row], columns=columns)
    result.table["phase"] = result.table["phase"].astype(int)
    result.meta = {"period": h, "scenario": str(scenario.path),
                   "controllers": [str(p) for p in ctrl_files]}
    return result


def _controller_parameters(scenario: Scenario, ph: Phase, ctrl: FmuInstance, y: np.ndarray,
                           index: dict[str, int], phase_parameters: dict[int, dict[str, Any]],
                           i: int) -> dict[str, Any]:
    """Scenario parameters the FMU has, goals from the current state, then the phase's own."""
    have = ctrl.fmu.variables
    params = {k: v for k, v in scenario.controller_parameters(ph).items() if k in have}
    for g in (1, 2):
        for c in (1, 2, 3):
            name = f"goal{g}.r[{c}]"
            src = f"grasp{g}.r[{c}]"
            if name in have and src in index:
                params[name] = float(y[index[src]])
    params.update(ph.parameters)
    params.update(phase_parameters.get(0, {}))
    params.update(phase_parameters.get(i, {}))
    return params
