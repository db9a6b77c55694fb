"""The co-simulation master: plant and controller FMUs connected by variable name.

Fixed step at the controller period h, zero-order hold: every input set at a communication point
t is held by the FMU over [t, t + h). The controllers of this package are delay-free sampled-data
controllers in standard FMI: their torques at t are computed from their inputs at t (direct
feedthrough, declared in ModelStructure), and doStep(t, h) only advances their own state. Three
couplings (names in cosim.couplings; ``run(..., coupling=)``, ``cosim run --coupling``); with P
the plant, C the controller:

``dependency-ordered`` (default; what any master that orders the exchange by the declared
dependencies does, and the paper's numbers)::

    per period [t, t + h):
        C.set(inputs = P.outputs(t))          # the exchange at t, in dependency order:
        P.set(tau = C.tau(t))                 #   C's tau depends on its inputs, so they go first
        record row t                          # P's outputs, tau(t), C's diagnostics at t
        C.doStep(t, h); P.doStep(t, h)        # any order: no value crosses during the steps

    The order of the exchange comes from the declared dependencies (:func:`exchange_order`). At
    a phase's first period C latches its start from P.outputs(t_s); its first step commits it.

``jacobi`` (what a naive parallel master does: every FMU stepped from t, outputs read after the
step and exchanged; the plant sees tau from the previous exchange, 0 over the first step)::

    phase start t_s: C.set(inputs = P.outputs(t_s))
    per period [t, t + h):
        record row t                          # P's outputs, the tau P holds, C's outputs read
                                              #   with it (NaN on a phase's first row)
        P.doStep(t, h); C.doStep(t, h)
        y = P.outputs(t + h); u = C.outputs(t + h)   # C's from its inputs at t
        P.set(tau = u.tau); C.set(inputs = y)

    so tau over [t_k, t_k + h) is C's output at t_k from the plant's outputs at t_(k-1); C's
    first step commits its latch from P.outputs(t_s); on a phase's first row the plant holds the
    previous phase's last tau (0 at the start of the run).

``gauss-seidel`` (sequential, plant first: each FMU's inputs are set from the newest outputs of
the other just before it is stepped)::

    phase start t_s: C.set(inputs = P.outputs(t_s))
    per period [t, t + h):
        P.set(tau = C.tau(t))                 # C's outputs now: at t, from its last inputs
        record row t
        P.doStep(t, h)
        C.set(inputs = P.outputs(t + h))
        C.doStep(t, h)                        # stepped from t with the plant's outputs at t + h

    so tau over [t_k, t_k + h) is C's output at t_k from P.outputs(t_k), as in the default
    coupling, but C's first step commits its latch (start time t_s) from the inputs it is
    stepped with, P.outputs(t_s + h): the phase's first row uses the start latched tentatively
    from P.outputs(t_s), the later rows the committed one. (With the plant at rest at t_s, as at
    the start of the reference runs, the two are the same.)

A row always holds the torques the plant applies over [t, t + h).

A run is a sequence of phases. At a boundary the master sends the plant the phase's events
(``grasp`` at the end of phase I), terminates and frees the old controller, instantiates the next
one with parameters from the scenario and from the current plant state, and goes on; the plant
instance runs through all phases.
"""

from __future__ import annotations

import ctypes
import logging
import threading
import time
from collections.abc import Callable, Container, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd
from tqdm import tqdm

from cosim import checks, limits, parameters
from cosim.couplings import COUPLINGS, DEFAULT_COUPLING
from cosim.fmu import (
    BoolVector,
    FmiCall,
    FmuError,
    FmuInstance,
    LoadedFmu,
    RealVector,
    load_fmu,
    pointer_arg,
)
from cosim.paths import fmu_dir
from cosim.scenario import Phase, Scenario
from cosim.tables import TablePool, TableStorage
from cosim.validation import validate_fmu

log = logging.getLogger(__name__)


class ConnectionMismatchError(FmuError):
    """A controller FMU cannot be connected to the plant (names the variable)."""


class ParameterSource(Protocol):
    """Where a run takes its period and FMU parameters from: a :class:`Scenario`, or the
    parameter sets of an SSP (:mod:`cosim.ssp`)."""

    @property
    def path(self) -> Path | None: ...

    @property
    def period(self) -> float: ...

    def plant_parameters(self) -> dict[str, Any]: ...

    def controller_parameters(self, phase: Phase, plant_outputs: Mapping[str, float],
                              has: Container[str]) -> dict[str, Any]: ...


class RunError(RuntimeError):
    """A run failed; ``result`` holds what was computed up to the failure."""

    def __init__(self, message: str, result: RunResult) -> None:
        super().__init__(message)
        self.result = result


class RunInterrupted(RunError):
    """A run ended by SIGINT (KeyboardInterrupt) after its current step."""


@dataclass
class PhaseRecord:
    index: int
    name: str
    controller: str          # path of the FMU used
    t_start: float
    t_end: float = float("nan")
    row_start: int = 0
    row_end: int = 0         # exclusive: rows of [t_start, t_end)
    wall_time: float = 0.0   # the phase, its controller's start included
    fmu_time: float = 0.0    # in the FMI calls of its step loop
    steps: int = 0
    end_reason: str = ""
    coupling: str = DEFAULT_COUPLING


@dataclass
class RunResult:
    name: str
    table: pd.DataFrame
    phases: list[PhaseRecord]
    status: str = "ok"
    wall_time: float = 0.0   # the whole run: set-up, every phase, the last row
    fmu_time: float = 0.0    # of the step loops' time, the part in FMI calls (ctypes included)
    steps: int = 0
    meta: dict[str, Any] = field(default_factory=dict)
    loop_time: float = 0.0   # the step loops' wall time: fmu_time + the master's own work
    #: see :attr:`values` (kept with the frame object it belongs to)
    _values: tuple[int, np.ndarray] | None = field(default=None, repr=False, compare=False)

    @property
    def values(self) -> np.ndarray | None:
        """The table's numbers as one float array (rows x columns of ``table``, the phase
        column as float): the array the master's table is a view of, while ``table`` is that
        frame (None once the table is replaced, e.g. by ``dataclasses.replace``, for a table
        made otherwise, and after pickling, which sends the frame alone). Do not change the
        master's frame in place if you read this."""
        if self._values is None or self._values[0] != id(self.table):
            return None
        return self._values[1]

    def keep_values(self, values: np.ndarray) -> None:
        """Record the array ``table`` is a view of (:attr:`values`)."""
        if values.shape != self.table.shape:
            raise ValueError(f"values {values.shape} are not the table's {self.table.shape}")
        self._values = (id(self.table), values)

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_values": None}

    @property
    def overhead_per_step(self) -> float:
        """The master's own work per step in the step loops (their wall time less the FMI
        calls'), s."""
        return (self.loop_time - self.fmu_time) / max(self.steps, 1)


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


def variable_unit(v: Any) -> str | None:
    """A model variable's unit: its own, else its declared type's (None: no unit declared)."""
    if v.unit is not None:
        return v.unit
    return v.declaredType.unit if v.declaredType is not None else None


def _unit_connects(name: str, c: Any, p: Any, unitless: list[tuple[str, str]]) -> bool:
    """Whether the controller's variable c connects to the plant's p by unit: the same unit,
    or none declared on c (then taken as p's and recorded in ``unitless``)."""
    if variable_unit(c) is None and variable_unit(p) is not None:
        unitless.append((name, variable_unit(p) or ""))
        return True
    return variable_unit(c) == variable_unit(p)


def _name_list(names: list[tuple[str, str]]) -> str:
    """[("q[1]", "rad"), ("q[2]", "rad"), ("x", "m")] -> "q[1..2] (rad), x (m)"."""
    groups: dict[tuple[str, str], list[int]] = {}
    for n, unit in names:
        base, _, index = n.rstrip("]").rpartition("[")
        key, i = ((base, unit), int(index)) if base and index.isdigit() else ((n, unit), 0)
        groups.setdefault(key, []).append(i)
    out = []
    for (base, unit), idx in groups.items():
        if idx == [0]:
            out.append(f"{base} ({unit})")
        else:
            contiguous = idx == list(range(idx[0], idx[0] + len(idx)))
            span = f"{idx[0]}..{idx[-1]}" if contiguous else ",".join(map(str, idx))
            out.append(f"{base}[{span}] ({unit})")
    return ", ".join(out)


def check_connection(plant: LoadedFmu, ctrl: LoadedFmu) -> tuple[list[str], list[str]]:
    """Inputs the controller reads (plant outputs) and the torques it writes (plant inputs).

    Raises ConnectionMismatchError naming the first variable that is missing, mis-typed or
    in another unit. Variables that declare no unit (some tools write none) are connected in
    the plant's unit, with one warning that names them."""
    pv, cv = plant.variables, ctrl.variables
    name = ctrl.path.name
    inputs = ctrl.names("input", None)
    unitless: list[tuple[str, str]] = []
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
        if not _unit_connects(n, c, p, unitless):
            raise ConnectionMismatchError(
                f"{name}: input '{n}' is in '{variable_unit(c)}', the plant output in "
                f"'{variable_unit(p)}'")
    torques = plant.names("input")
    for n in torques:
        c = cv.get(n)
        if c is None or c.causality != "output":
            raise ConnectionMismatchError(f"{name}: has no output '{n}' to drive the plant input")
        if c.type != "Real" or not _unit_connects(n, c, pv[n], unitless):
            raise ConnectionMismatchError(f"{name}: output '{n}' must be Real in "
                                          f"'{variable_unit(pv[n])}', is {c.type} in "
                                          f"'{variable_unit(c)}'")
    if unitless:
        log.warning("%s: %d variable(s) declare no unit and are connected in the plant's "
                    "units: %s", name, len(unitless), _name_list(unitless))
    return inputs, torques


#: one connection by name: (source FMU, destination FMU, variable name on both sides)
Connection = tuple[str, str, str]
#: one hop of the exchange: (source FMU, destination FMU, the names it carries)
Hop = tuple[str, str, list[str]]


def direct_dependencies(fmu: LoadedFmu) -> dict[str, set[str] | None]:
    """Output name -> the inputs it depends on directly (ModelStructure/Outputs); None where the
    description declares none, which in FMI means every input."""
    out: dict[str, set[str] | None] = {}
    for u in fmu.model_description.outputs:
        deps = u.dependencies
        out[u.variable.name] = None if deps is None else {
            v.name for v in deps if v.causality == "input"}
    return out


def exchange_order(fmus: Mapping[str, LoadedFmu], connections: Sequence[Connection]) -> list[Hop]:
    """The exchange at a communication point as hops, in an order in which every output is read
    after each connected input it depends on directly has been set. A connection's level is 0
    when its source output depends on no connected input, else one more than the connections
    into those inputs; hops are the connections of one level and one direction, in the given
    order. Raises ConnectionMismatchError naming the variables of an algebraic loop."""
    deps = {key: direct_dependencies(f) for key, f in fmus.items()}
    into = {(c[1], c[2]): c for c in connections}  # (FMU, input) -> its connection

    def upstream(c: Connection) -> list[Connection]:
        """The connections into the inputs c's source output depends on."""
        src, _, name = c
        d = deps[src].get(name, set())
        return [p for (fmu, inp), p in into.items() if fmu == src and (d is None or inp in d)]

    level: dict[Connection, int] = {}

    def visit(c: Connection, path: tuple[Connection, ...]) -> int:
        if c in path:
            loop = " -> ".join(f"{s}.{n}" for s, _, n in (*path[path.index(c):], c))
            raise ConnectionMismatchError(f"algebraic loop in the connections: {loop}")
        if c not in level:
            level[c] = 1 + max((visit(p, (*path, c)) for p in upstream(c)), default=-1)
        return level[c]

    for c in connections:
        visit(c, ())
    hops: list[Hop] = []
    for lv in sorted(set(level.values())):
        groups: dict[tuple[str, str], list[str]] = {}
        for src, dst, name in connections:
            if level[(src, dst, name)] == lv:
                groups.setdefault((src, dst), []).append(name)
        hops += [(src, dst, names) for (src, dst), names in groups.items()]
    return hops


def _warn_without_feedthrough(ctrl: LoadedFmu, torques: list[str]) -> None:
    """A controller whose torques depend on none of its inputs computes them in its step, from
    the inputs before it: in any standard master they then act one period late."""
    deps = direct_dependencies(ctrl)
    if all(deps.get(n) == set() for n in torques):
        log.warning("%s: its torques declare no direct feedthrough from its inputs "
                    "(ModelStructure/Outputs), so they are the values of its previous step and "
                    "act one period late", ctrl.path.name)


class FmuCache:
    """The loaded FMUs of a caller, by file: each file is unzipped, its model description read
    (and, with ``validate``, validated: once per file content, :mod:`cosim.validation`) once,
    then reused by every run planned with the cache. The runs' in-memory tables take their
    memory from the cache's :attr:`table_pool` (:class:`~cosim.tables.TablePool`): a table's
    memory is reused by the next run once nothing refers to the table.

    A :class:`~cosim.fmu.LoadedFmu` is the file, its unzip folder, the parsed description and,
    from its first instance on, the loaded binary, which its instances share (the binaries
    keep no global mutable state: an instance's data is its own); nothing of a run changes it.
    So a run still gets FMU instances of its own, and reusing the cache changes no result. A
    file that changes on disk (another size or modification time) is loaded again. ``loads``
    counts the files loaded. Whoever makes the cache owns it: :meth:`cleanup` (or ``with
    FmuCache() as cache:``) removes the unzip folders and unloads the binaries once no run
    needs them. Safe to share between threads."""

    def __init__(self, validate: bool = True) -> None:
        self.validate = validate
        self.loads = 0
        self.table_pool = TablePool()
        self._loaded: dict[Path, tuple[tuple[int, int], LoadedFmu]] = {}
        self._stale: list[LoadedFmu] = []  # replaced by a newer file: removed at cleanup
        self._lock = threading.Lock()

    def get(self, path: str | Path) -> LoadedFmu:
        """The loaded FMU of a file (loaded now if it is not yet, or changed since)."""
        path = Path(path).resolve()
        with self._lock:
            try:
                st = path.stat()
            except OSError:
                raise FileNotFoundError(f"FMU not found: {path}") from None
            if not path.is_file():
                raise FileNotFoundError(f"FMU not found: {path}")
            signature = (st.st_size, st.st_mtime_ns)
            known = self._loaded.get(path)
            if known is not None and known[0] == signature:
                return known[1]
            loaded = self._load(path)
            if known is not None:
                self._stale.append(known[1])
            self._loaded[path] = (signature, loaded)
            return loaded

    def _load(self, path: Path) -> LoadedFmu:
        try:
            problems = validate_fmu(str(path)) if self.validate else []
            loaded = load_fmu(path)
        except FmuError:
            raise
        except Exception as e:  # noqa: BLE001 - fmpy's errors for what is not an FMU vary
            raise FmuError(f"{path} is not an FMU ({type(e).__name__}: {e})") from None
        if problems:
            loaded.cleanup()
            raise FmuError(f"{path.name} does not validate: " + "; ".join(problems))
        self.loads += 1
        return loaded

    def __len__(self) -> int:
        return len(self._loaded)

    def cleanup(self) -> None:
        """Remove every unzip folder; the cache is empty after (and may be used again)."""
        with self._lock:
            for f in [*(f for _, f in self._loaded.values()), *self._stale]:
                f.cleanup()
            self._loaded.clear()
            self._stale.clear()

    def __enter__(self) -> FmuCache:
        return self

    def __exit__(self, *exc: object) -> None:
        self.cleanup()


Predicate = Callable[[np.ndarray], bool]


def _predicate(name: str, tol: float, index: dict[str, int]) -> Predicate:
    k = name[4]  # "hand1_at_goal" -> "1"
    r = [index[f"hand{k}.r[{i}]"] for i in (1, 2, 3)]
    v = [index[f"hand{k}.v[{i}]"] for i in (1, 2, 3)]
    g = [index[f"grasp{k}.r[{i}]"] for i in (1, 2, 3)]

    def holds(y: np.ndarray) -> bool:
        return bool(np.linalg.norm(y[r] - y[g]) < tol and np.linalg.norm(y[v]) < tol)

    return holds


@dataclass
class PhasePlan:
    """One phase, resolved and connected before the run starts (:func:`plan_phases`)."""

    index: int                    # 1-based
    phase: Phase
    path: Path                    # the controller FMU
    fmu: LoadedFmu
    inputs: list[str]             # the controller's inputs (plant outputs of the same names)
    diagnostics: list[str]        # its outputs other than the torques
    parameters: dict[str, Any]    # the phase's own, then those for every phase, then for this one
    steps: int                    # periods at the most
    exchange: list[Hop]           # the dependency-ordered exchange ("plant" / "controller")


@dataclass
class PlannedRun:
    """A scenario's run, planned and checked before it runs (:func:`plan`)."""

    scenario: Scenario
    name: str
    plant: LoadedFmu
    plans: list[PhasePlan]
    coupling: str = DEFAULT_COUPLING
    storage: TableStorage = field(default_factory=TableStorage)  # where its table goes

    @property
    def table_shape(self) -> tuple[int, int]:
        """(rows, columns) of the result table at the most."""
        return _table_rows(self.plans), len(Recorder.layout(self.plant, _diagnostics(self.plans)))

    @property
    def table_bytes(self) -> int:
        """The bytes of the result table at the most."""
        return Recorder.nbytes(self.plant, _diagnostics(self.plans), _table_rows(self.plans))

    def fmus(self) -> list[LoadedFmu]:
        """The FMUs it uses, the plant first, each once."""
        out = [self.plant]
        for p in self.plans:
            if p.fmu not in out:
                out.append(p.fmu)
        return out

    def run(self, progress: bool = True) -> RunResult:
        return simulate(self.scenario, self.name, self.plant, self.plans, progress=progress,
                        coupling=self.coupling, storage=self.storage)


def _diagnostics(plans: Sequence[PhasePlan]) -> list[tuple[str, list[str]]]:
    """(FMU file stem, diagnostics) of each phase's controller, for the Recorder."""
    return [(p.path.stem, p.diagnostics) for p in plans]


def _table_rows(plans: Sequence[PhasePlan]) -> int:
    """The rows of a run's table at the most: one per step and the final state."""
    return sum(p.steps for p in plans) + 1


def simulate(source: ParameterSource, run_name: str, plant: LoadedFmu, plans: list[PhasePlan],
             *, progress: bool = True, start_time: float = 0.0,
             coupling: str = DEFAULT_COUPLING, storage: TableStorage | None = None) -> RunResult:
    """Run planned phases (:func:`plan_phases`) from ``start_time``: a new plant instance through
    every phase, a new controller instance per phase, parameters from ``source``; ``storage``:
    where the table goes (default: by the memory limit, :mod:`cosim.tables`). Raises
    :class:`RunError` (its ``result`` holds the rows computed) if a step or a call fails."""
    return _Simulation(source, run_name, plant, plans, progress, start_time,
                       coupling=coupling, storage=storage).run()


def plan(scenario: Scenario, run_name: str, cache: FmuCache, *,
         plant_fmu: str | Path | None = None,
         controllers: dict[int, str | Path] | None = None,
         phase_parameters: dict[int, dict[str, Any]] | None = None,
         coupling: str = DEFAULT_COUPLING) -> PlannedRun:
    """Plan one of the scenario's runs and check everything before it runs (arguments as for
    :func:`run`): the phases named exist, the FMUs connect, the robot models agree, the FMUs
    accept their parameters (the dry pass) and the grasp points are within reach (whether the
    results fit on disk is the invocation's check, :func:`cosim.checks.check_space`). The FMUs
    come from ``cache``, which the caller keeps (and cleans up) for as long as the planned run
    is used."""
    if run_name not in scenario.runs:
        raise KeyError(f"unknown run '{run_name}'; the scenario has {sorted(scenario.runs)}")
    if coupling not in COUPLINGS:
        raise ValueError(f"unknown coupling '{coupling}'; one of {', '.join(COUPLINGS)}")
    plant_f, plans = _plan_run(scenario, run_name, cache, plant_fmu, controllers or {},
                               phase_parameters or {})
    return PlannedRun(scenario, run_name, plant_f, plans, coupling,
                      TableStorage(pool=cache.table_pool))


def run(
    scenario: Scenario,
    run_name: str,
    *,
    plant_fmu: str | Path | None = None,
    controllers: dict[int, str | Path] | None = None,
    phase_parameters: dict[int, dict[str, Any]] | None = None,
    progress: bool = True,
    validate: bool = True,
    coupling: str = DEFAULT_COUPLING,
    cache: FmuCache | None = None,
) -> RunResult:
    """Run one of the scenario's runs; returns the result table as a pandas DataFrame.

    controllers: phase index (1-based; 0 = every phase) -> FMU path or identifier that replaces
    the phase's controller. phase_parameters: phase index (0 = all) -> extra FMU parameters.
    coupling: one of COUPLINGS (the module's docstring gives their call sequences). Every check
    of :mod:`cosim.checks` is made before the run starts.

    cache: the FMUs loaded by earlier runs (:class:`FmuCache`; its own ``validate`` applies, not
    this one); the caller owns it and the run leaves it as it is. Without it, the FMUs are
    loaded for this run and removed after it."""
    fmus = FmuCache(validate) if cache is None else cache
    try:
        return plan(scenario, run_name, fmus, plant_fmu=plant_fmu, controllers=controllers,
                    phase_parameters=phase_parameters, coupling=coupling).run(progress)
    finally:
        if cache is None:
            fmus.cleanup()


def _plan_run(scenario: Scenario, run_name: str, cache: FmuCache, plant_fmu: str | Path | None,
              controllers: dict[int, str | Path],
              phase_parameters: dict[int, dict[str, Any]]) -> tuple[LoadedFmu, list[PhasePlan]]:
    """The plant FMU and every phase's plan of a scenario's run, checked (see :func:`plan`)."""
    phases = scenario.runs[run_name]
    for option, keys in (("--controller", controllers), ("--param", phase_parameters)):
        checks.check_phase_numbers(option, [k for k in keys if k], {run_name: len(phases)})
    plant_file = Path(plant_fmu) if plant_fmu else fmu_dir() / "space_robot_plant.fmu"
    if not plant_file.exists():
        raise FileNotFoundError(f"plant FMU not found: {plant_file}")
    plant_f = cache.get(plant_file)
    _check_robot(plant_f, scenario)
    plans = plan_phases(phases, plant_f, cache, scenario.period, controllers, phase_parameters)
    checks.check_robot_models(plant_f, plans)
    y, index = checks.dry_start(plant_f, scenario.plant_parameters(), plans,
                                lambda p, y, i: controller_start_parameters(scenario, p, y, i))
    packed = plant_f.unzip_dir / checks.ROBOT_URDF
    checks.check_reach(packed if packed.is_file() else scenario.robot, plans, y, index)
    return plant_f, plans


def plan_phases(phases: list[Phase], plant_f: LoadedFmu, cache: FmuCache, h: float,
                controllers: Mapping[int, str | Path] | None = None,
                phase_parameters: Mapping[int, dict[str, Any]] | None = None
                ) -> list[PhasePlan]:
    """Resolve and connect every phase's controller before anything runs: the FMU (the phase's
    own, or ``controllers``: phase (1-based; 0 = every phase) -> FMU path or identifier) from
    ``cache``, its connection to the plant (:func:`check_connection`) and exchange order, its
    parameters (the phase's, then ``phase_parameters`` of phase 0, then of the phase: each must
    be a variable of the FMU, in range) and its number of periods of ``h``."""
    controllers = controllers or {}
    phase_parameters = phase_parameters or {}
    plans: list[PhasePlan] = []
    connections: dict[Path, tuple[list[str], list[str]]] = {}  # checked once per FMU file
    for i, ph in enumerate(phases, start=1):
        path = resolve_controller(controllers.get(i, controllers.get(0, ph.controller)))
        cf = cache.get(path)
        if cf.path not in connections:
            connections[cf.path] = check_connection(plant_f, cf)
            _warn_without_feedthrough(cf, connections[cf.path][1])
        inputs, torques = connections[cf.path]
        exchange = exchange_order({"plant": plant_f, "controller": cf},
                                  [("plant", "controller", n) for n in inputs]
                                  + [("controller", "plant", n) for n in torques])
        extra = {**ph.parameters, **phase_parameters.get(0, {}), **phase_parameters.get(i, {})}
        missing = [k for k in extra if k not in cf.variables]
        if missing:
            raise ConnectionMismatchError(f"{path.name}: phase {i} ({ph.name}) sets unknown "
                                          f"parameter(s) {missing}")
        where = f"phase {i} ({ph.name}): {path.name}"
        checks.check_parameter_values(cf, extra, where)
        diagnostics = [n for n in cf.names("output") if n not in torques]
        steps = checks.steps_of(ph.duration, h, f"phase {i} ({ph.name})")
        plans.append(PhasePlan(i, ph, path, cf, inputs, diagnostics, extra, steps, exchange))
    return plans


def _check_robot(plant: LoadedFmu, scenario: Scenario) -> None:
    packed = plant.unzip_dir / "resources" / "robot.urdf"
    if packed.exists() and packed.read_bytes() != scenario.robot.read_bytes():
        raise FmuError(f"{plant.path.name} was built for another robot than {scenario.robot}; "
                       "rebuild the FMUs with -DDUALARM_ROBOT_URDF=<that file>")


class Recorder:
    """The result table: its column layout (:meth:`layout`, the one owner of it) and the writes
    of its rows (one array, allocated for the whole run, which the FMUs' gets write straight
    into: in memory, or mapped from a file when it exceeds the memory limit, see
    :mod:`cosim.tables`).

    Columns: time, phase, grasp command, the plant's Real outputs, its Boolean outputs, the
    torques, then each controller's diagnostics as ``<FMU file stem>.<name>`` (one column per
    name and file, in the order the phases first use them). A row holds the plant outputs at
    its time and the torques applied from then on; the outputs that depend directly on the
    torques (``feedthrough``, e.g. power) and the Boolean outputs are read from the plant when
    the row is sampled, after the torques are set. The Boolean outputs are read into a table of
    the FMI Boolean type of their own, converted to the result table's floats in :meth:`table`;
    phase and grasp are filled for a phase's rows at once (:meth:`fill`)."""

    def __init__(self, plant: FmuInstance, diagnostics: Sequence[tuple[str, Sequence[str]]],
                 n_rows: int, storage: TableStorage | None = None) -> None:
        fmu = plant.fmu
        self.plant = plant
        self.outputs = fmu.names("output")
        self.booleans = fmu.names("output", "Boolean")
        self.torques = fmu.names("input")
        self.index = {n: i for i, n in enumerate(self.outputs)}
        torque_set = set(self.torques)
        self.feedthrough = [u.variable.name for u in fmu.model_description.outputs
                            if u.variable.type == "Real" and u.dependencies is not None
                            and any(d.name in torque_set for d in u.dependencies)]
        self.columns = self.layout(fmu, diagnostics)
        self._out_end = 3 + len(self.outputs)
        self._tau0 = self._out_end + len(self.booleans)
        self._diag0 = self._tau0 + len(self.torques)
        self._diag_cols = self.columns[self._diag0:]
        self._ft_cols = np.array([3 + self.index[n] for n in self.feedthrough], dtype=np.intp)
        self._pft = plant.real_vector(self.feedthrough)
        self._pbool = plant.bool_vector(self.booleans)
        self.on_disk, (self.data, self.bools) = (storage or TableStorage()).arrays(
            [((n_rows, len(self.columns)), np.dtype(np.float64)),
             ((n_rows, len(self.booleans)), plant.bool_dtype)],
            f"the result table ({n_rows} rows x {len(self.columns)} columns)")
        # a committed row's time, phase, grasp and plant outputs are all written by then (a
        # table's memory may be a previous table's: TablePool); its torques and diagnostics
        # are NaN where nothing was read (the last row, other controllers' diagnostics)
        self.data[:, self._tau0:] = np.nan
        self.bools[...] = 0
        self.row = 0  # rows committed

    @staticmethod
    def layout(fmu: LoadedFmu, diagnostics: Sequence[tuple[str, Sequence[str]]]) -> list[str]:
        """The columns of a table of this plant and the controllers' diagnostics (FMU file
        stem, names; in the order the phases use them)."""
        diag: list[str] = []
        for stem, names in diagnostics:
            diag += [f"{stem}.{n}" for n in names if f"{stem}.{n}" not in diag]
        return ["time", "phase", "grasp", *fmu.names("output"), *fmu.names("output", "Boolean"),
                *fmu.names("input"), *diag]

    @classmethod
    def nbytes(cls, fmu: LoadedFmu, diagnostics: Sequence[tuple[str, Sequence[str]]],
               n_rows: int) -> int:
        """The bytes of a table of ``n_rows`` (8 per number, at most 4 per Boolean)."""
        return n_rows * (8 * len(cls.layout(fmu, diagnostics))
                         + 4 * len(fmu.names("output", "Boolean")))

    def diagnostic_columns(self, stem: str, names: list[str]) -> np.ndarray:
        """Column numbers of a controller's diagnostics (for :meth:`sample`)."""
        return np.array([self._diag0 + self._diag_cols.index(f"{stem}.{n}") for n in names],
                        dtype=np.intp)

    def _plant_values(self, t: float, outputs: np.ndarray) -> None:
        r = self.data[self.row]
        r[0] = t
        r[3:self._out_end] = outputs
        if len(self._ft_cols):
            r[self._ft_cols] = self.plant.get(self._pft)
        self.bools[self.row] = self.plant.get_bool(self._pbool)

    def sample(self, t: float, outputs: np.ndarray, controller_out: np.ndarray,
               diag_cols: np.ndarray) -> None:
        """Write the next row (not yet committed): the plant outputs read at t, and the
        controller's outputs, the torques then its diagnostics (in ``diag_cols``)."""
        self._plant_values(t, outputs)
        r = self.data[self.row]
        ntau = len(self.torques)
        r[self._tau0:self._diag0] = controller_out[:ntau]
        r[diag_cols] = controller_out[ntau:]

    def commit(self) -> None:
        """The sampled row belongs to the table (its step succeeded)."""
        self.row += 1

    def fill(self, start: int, stop: int, phase: int, grasp: float) -> None:
        """The phase and grasp columns of rows [start, stop)."""
        self.data[start:stop, 1] = phase
        self.data[start:stop, 2] = grasp

    def final(self, t: float, phase: int, grasp: float, outputs: np.ndarray) -> None:
        """The last row: the state at the end, no torques."""
        self._plant_values(t, outputs)
        self.fill(self.row, self.row + 1, phase, grasp)
        self.commit()

    def table(self) -> pd.DataFrame:
        """The committed rows: a frame over the table's array, not a copy of it."""
        self.data[:self.row, self._out_end:self._tau0] = self.bools[:self.row]
        return pd.DataFrame(self.data[:self.row], columns=self.columns, copy=False)

    # ---- the rows' memory, for gets straight into the table -----------------------------------
    def address(self, row: int, column: int) -> int:
        """The address of the value at (row, column) of the table."""
        return int(self.data.ctypes.data) + (row * self.data.shape[1] + column) * 8

    def bool_address(self, row: int) -> int:
        """The address of a row of the Boolean outputs' table."""
        return int(self.bools.ctypes.data) + row * self.bools.strides[0]

    def feedthrough_runs(self) -> list[tuple[int, list[str]]]:
        """The feedthrough outputs as runs of adjacent columns: (first column, names)."""
        runs: list[tuple[int, list[str]]] = []
        for col, name in sorted(zip(self._ft_cols.tolist(), self.feedthrough, strict=True)):
            if runs and runs[-1][0] + len(runs[-1][1]) == col:
                runs[-1][1].append(name)
            else:
                runs.append((col, [name]))
        return runs

    @property
    def torque_column(self) -> int:
        return self._tau0

    @property
    def bool_vector(self) -> BoolVector:
        return self._pbool


def controller_start_parameters(source: ParameterSource, plan: PhasePlan, y: np.ndarray,
                                index: Mapping[str, int]) -> dict[str, Any]:
    """The parameters a phase's controller is initialised with: the source's (the scenario's,
    the goals from the plant outputs ``y`` at the phase start, ``index``: name -> position in
    ``y``), then the phase's own."""
    outputs = {name: float(y[index[name]]) for name in parameters.FROM_PLANT_OUTPUTS.values()
               if name in index}
    params: dict[str, Any] = dict(source.controller_parameters(plan.phase, outputs,
                                                               plan.fmu.variables))
    params.update(plan.parameters)
    return params


def _pending_torque_norm(rec: Recorder, t: float) -> float | None:
    """|tau| of the row sampled at t and not committed (its step failed), if there is one."""
    if rec.row >= len(rec.data) or rec.data[rec.row, 0] != t:
        return None
    cols = [rec.columns.index(n) for n in rec.torques]
    tau = rec.data[rec.row, cols]
    with np.errstate(over="ignore"):
        return float(np.linalg.norm(tau)) if np.isfinite(tau).all() else None


@dataclass
class _Link:
    """A phase's controller instance and the vectors of its exchange with the plant."""

    ctrl: FmuInstance
    hops: list[tuple[FmuInstance, RealVector, FmuInstance, RealVector]]  # dependency-ordered
    cin: RealVector               # the controller's inputs
    pin: RealVector               # the plant outputs of the same names
    cout: RealVector              # its torques, then its diagnostics
    ntau: int
    dcols: np.ndarray             # the diagnostics' columns in the table
    diag_held: np.ndarray         # jacobi: the diagnostics read with the tau the plant holds


class _OrderedPeriod:
    """The FMI calls of a dependency-ordered period for a phase, prepared once: the exchange in
    the order of its hops, then the row's reads, then the steps. The plant's outputs and the
    controller's torques and diagnostics are read straight into the table's current row, the
    torques set from there; an exchange between other variables goes through a buffer the two
    calls share. ``moving``: the pointers that follow the row, (pointer, its address at row 0,
    bytes per row)."""

    def __init__(self, link: _Link) -> None:
        self.link = link
        self.calls: list[FmiCall] = []
        self.moving: list[tuple[Any, int, int]] = []
        self.t_arg = ctypes.c_double(0.0)
        self.ctrl_step: FmiCall
        self.plant_step: FmiCall

    def _row_pointer(self, rec: Recorder, column: int) -> Any:
        ptr = pointer_arg()
        self.moving.append((ptr, rec.address(0, column), rec.address(1, 0) - rec.address(0, 0)))
        return ptr

    @classmethod
    def prepare(cls, sim: _Simulation, link: _Link) -> _OrderedPeriod | None:
        """The calls, or None where the layout does not allow them (a controller's diagnostics
        not in adjacent columns, torques not set as one vector from the controller's get):
        then the periods go one by one."""
        rec, plant, ctrl = sim.rec, sim.plant, link.ctrl
        dcols = link.dcols.tolist()
        if dcols and dcols != list(range(dcols[0], dcols[0] + len(dcols))):
            return None
        pp = cls(link)
        pp.calls.append(plant.get_call(sim.pout, pp._row_pointer(rec, 3)))
        tau_ptr = pp._row_pointer(rec, rec.torque_column)
        diagnostics_read, torques_read = not dcols, False
        for src, svec, dst, dvec in link.hops:
            if dst is plant and list(dvec.names) == rec.torques:
                with_diag = not diagnostics_read and dcols[0] == rec.torque_column + link.ntau
                pp.calls.append(src.get_call(link.cout if with_diag else svec, tau_ptr))
                pp.calls.append(dst.set_call(dvec, tau_ptr))
                diagnostics_read, torques_read = diagnostics_read or with_diag, True
            else:
                shared = (ctypes.c_double * len(svec.names))()
                pp.calls.append(src.get_call(svec, ctypes.cast(shared, ctypes.c_void_p)))
                pp.calls.append(dst.set_call(dvec, ctypes.cast(shared, ctypes.c_void_p)))
        if not torques_read:  # the torques reach the plant otherwise: recorded one by one
            return None
        if not diagnostics_read:
            diag = ctrl.real_vector(link.cout.names[link.ntau:])
            pp.calls.append(ctrl.get_call(diag, pp._row_pointer(rec, dcols[0])))
        for column, names in rec.feedthrough_runs():
            pp.calls.append(plant.get_call(plant.real_vector(names),
                                           pp._row_pointer(rec, column)))
        if rec.booleans:
            bptr = pointer_arg()
            pp.moving.append((bptr, rec.bool_address(0), rec.bool_address(1) - rec.bool_address(0)))
            pp.calls.append(plant.get_bool_call(rec.bool_vector, bptr))
        pp.ctrl_step = ctrl.step_call(pp.t_arg, sim.h)
        pp.plant_step = plant.step_call(pp.t_arg, sim.h)
        return pp


class _Simulation:
    """One run: the plant instance through every phase, a controller instance per phase."""

    def __init__(self, scenario: ParameterSource, run_name: str, plant_f: LoadedFmu,
                 plans: list[PhasePlan], progress: bool, start_time: float = 0.0, *,
                 coupling: str = DEFAULT_COUPLING, storage: TableStorage | None = None) -> None:
        self.scenario = scenario
        self.name = run_name
        self.plans = plans
        self.coupling = coupling
        self.h = scenario.period
        self.plant = FmuInstance(plant_f, "plant")
        try:
            self.rec = Recorder(self.plant, _diagnostics(plans), _table_rows(plans), storage)
        except BaseException:
            self.plant.close(terminate=False)
            raise
        self.pout = self.plant.real_vector(self.rec.outputs)
        self.ptau = self.plant.real_vector(self.rec.torques)
        self.tau_held = np.zeros(len(self.rec.torques))  # jacobi: what the plant holds
        self.records: list[PhaseRecord] = []
        self.result = RunResult(run_name, pd.DataFrame(), self.records)
        self.fmu_time = 0.0
        self.loop_time = 0.0
        self._fmu_phase = 0.0
        self.t = start_time
        self.grasp = 0.0
        self.ctrl: FmuInstance | None = None
        self.bar = tqdm(total=sum(p.steps for p in plans), disable=not progress, desc=run_name,
                        unit="step", mininterval=0.5, leave=False)
        # the method's name, not the bound method: no reference cycle keeps a finished run's
        # table alive until the garbage collector runs
        self._period_name = {"dependency-ordered": "_period_ordered",
                             "jacobi": "_period_jacobi",
                             "gauss-seidel": "_period_gauss_seidel"}[coupling]

    def run(self) -> RunResult:
        rec, plant, result = self.rec, self.plant, self.result
        t_run = time.perf_counter()
        failed = False
        result.meta = {"period": self.h, "scenario": str(self.scenario.path),
                       "controllers": [str(p.path) for p in self.plans],
                       "coupling": self.coupling, "limits": limits.of_plant(plant.fmu),
                       "table_on_disk": rec.on_disk}
        try:
            plant_parameters = self.scenario.plant_parameters()
            self.grasp = 1.0 if plant_parameters.get("grasp") else 0.0  # the command in force
            plant.initialize(start_time=self.t, parameters=plant_parameters)
            self.tau_held = plant.get(self.ptau).copy()
            for plan in self.plans:
                self._phase(plan)
            rec.final(self.t, len(self.plans), self.grasp, plant.get(self.pout))
        except (Exception, KeyboardInterrupt) as e:
            failed = True
            raise self._failure(e) from e
        finally:
            self.bar.close()
            # after a failure an instance may be in the Error state: free it, no terminate
            if self.ctrl is not None:
                self.ctrl.close(terminate=not failed)
            plant.close(terminate=not failed)
            result.wall_time = time.perf_counter() - t_run
            result.fmu_time = self.fmu_time
            result.loop_time = self.loop_time
            result.steps = sum(r.steps for r in self.records)
            result.table = rec.table()
            result.table["phase"] = result.table["phase"].astype(int)
            result.keep_values(rec.data[:rec.row])
        return result

    def _failure(self, e: BaseException) -> RunError:
        """The error of a run that ``e`` ended (SIGINT: :class:`RunInterrupted`); the phase it
        ended in is recorded as ended then, and the result keeps the committed rows. A failed
        step's message gives the torque norm the plant was given over it."""
        interrupted = isinstance(e, KeyboardInterrupt)
        how = "interrupted" if interrupted else "failed"
        reason = "SIGINT" if interrupted else str(e)
        if self.records and np.isnan(self.records[-1].t_end):
            last = self.records[-1]
            last.t_end, last.row_end, last.end_reason = self.t, self.rec.row, how
        self.result.status = f"{how}: {reason}"
        tau = None if interrupted else _pending_torque_norm(self.rec, self.t)
        applied = f" (|tau| over the failed step: {tau:.3g} N m)" if tau is not None else ""
        message = f"run '{self.name}' {how} at t={self.t:.4f} s: {reason}{applied}"
        return (RunInterrupted if interrupted else RunError)(message, self.result)

    def _start_controller(self, plan: PhasePlan, y: np.ndarray) -> FmuInstance:
        """The phase's controller, initialised at t with its parameters."""
        ctrl = FmuInstance(plan.fmu, f"controller{plan.index}")
        self.ctrl = ctrl
        params = controller_start_parameters(self.scenario, plan, y, self.rec.index)
        ctrl.time = self.t
        ctrl.initialize(start_time=self.t, parameters=params)
        return ctrl

    def _link(self, plan: PhasePlan, ctrl: FmuInstance) -> _Link:
        fmus = {"plant": self.plant, "controller": ctrl}
        hops = [(fmus[src], fmus[src].real_vector(names), fmus[dst], fmus[dst].real_vector(names))
                for src, dst, names in plan.exchange]
        return _Link(ctrl, hops, ctrl.real_vector(plan.inputs),
                     self.plant.real_vector(plan.inputs),
                     ctrl.real_vector(self.rec.torques + plan.diagnostics), len(self.rec.torques),
                     self.rec.diagnostic_columns(plan.path.stem, plan.diagnostics),
                     np.full(len(plan.diagnostics), np.nan))

    def _phase(self, plan: PhasePlan) -> None:
        ph, plant, rec = plan.phase, self.plant, self.rec
        record = PhaseRecord(plan.index, ph.name, str(plan.path), t_start=self.t,
                             row_start=rec.row, coupling=self.coupling)
        self.records.append(record)
        t_phase = time.perf_counter()
        link = self._link(plan, self._start_controller(plan, plant.get(self.pout)))
        if self.coupling != DEFAULT_COUPLING:  # the new controller's inputs at the phase start
            link.ctrl.set(link.cin, plant.get(link.pin))
        until = _predicate(ph.until, ph.tolerance, rec.index) if ph.until else None
        record.end_reason = "duration"
        prepared = _OrderedPeriod.prepare(self, link) if self.coupling == DEFAULT_COUPLING \
            and until is None else None
        self._fmu_phase = 0.0
        t_loop = time.perf_counter()
        try:
            if prepared is not None:
                self._periods_prepared(prepared, plan, record)
            else:
                self._periods(link, plan, record, until)
        finally:
            self.loop_time += time.perf_counter() - t_loop
            record.fmu_time = self._fmu_phase
            self.fmu_time += self._fmu_phase
            rec.fill(record.row_start, rec.row, plan.index, self.grasp)
        record.t_end = self.t
        record.row_end = rec.row
        link.ctrl.close()
        self.ctrl = None
        for ev in ph.events_at_end:
            self.grasp = 1.0 if ev == "grasp" else 0.0
            plant.set_boolean("grasp", ev == "grasp")
        record.wall_time = time.perf_counter() - t_phase

    def _periods(self, link: _Link, plan: PhasePlan, record: PhaseRecord,
                 until: Predicate | None) -> None:
        """A phase's periods one by one through :attr:`_period_name` (any coupling, an ``until``
        predicate)."""
        plant, rec = self.plant, self.rec
        period: Callable[[_Link, int, np.ndarray], None] = getattr(self, self._period_name)
        for k in range(plan.steps):
            y = plant.get(self.pout)
            if until is not None and k > 0 and until(y):
                record.end_reason = plan.phase.until or ""
                break
            t0 = time.perf_counter()
            period(link, plan.index, y)
            self._fmu_phase += time.perf_counter() - t0
            rec.commit()
            record.steps += 1
            self.t = plant.time
            if k % 200 == 199:
                self.bar.update(200)

    def _periods_prepared(self, pp: _OrderedPeriod, plan: PhasePlan,
                          record: PhaseRecord) -> None:
        """A phase's dependency-ordered periods with every FMI call prepared (_OrderedPeriod):
        per period the row's pointers moved, its time written, the calls made; the time in the
        calls (ctypes included) is the FMU time, the rest the master's."""
        rec, h, pc = self.rec, self.h, time.perf_counter
        row, t, fmu, k = rec.row, self.t, 0.0, 0
        times, t_arg = rec.data[:, 0], pp.t_arg   # the time column (a 1-D view: cheaper)
        moving = [(ptr, address + row * stride, stride) for ptr, address, stride in pp.moving]
        calls = [(c.fn, c.args, c) for c in pp.calls]
        ctrl, plant = pp.ctrl_step, pp.plant_step
        cfn, cargs, pfn, pargs = ctrl.fn, ctrl.args, plant.fn, plant.args
        try:
            for k in range(plan.steps):
                for ptr, address, stride in moving:
                    ptr.value = address + k * stride
                times[row + k] = t
                t_arg.value = t
                t0 = pc()
                for fn, args, call in calls:
                    status = fn(*args)
                    if status > 1:
                        call.check(status, t)
                status = cfn(*cargs)
                if status > 1:
                    ctrl.check(status, t)
                status = pfn(*pargs)
                t1 = pc()
                if status > 1:
                    plant.check(status, t)
                fmu += t1 - t0
                t += h
                if k % 200 == 199:
                    self.bar.update(200)
            k = plan.steps
        finally:  # k periods done, t after them
            rec.row = row + k
            record.steps += k
            self.t = self.plant.time = pp.link.ctrl.time = t
            self._fmu_phase += fmu

    # ---- one period [t, t + h) per coupling (sequences: the module's docstring) ---------------
    def _period_ordered(self, link: _Link, phase: int, y: np.ndarray) -> None:
        for src, svec, dst, dvec in link.hops:
            dst.set(dvec, src.get(svec))
        u = link.ctrl.get(link.cout)
        self.rec.sample(self.t, y, u, link.dcols)
        link.ctrl.step(self.h)
        self.plant.step(self.h)

    def _period_jacobi(self, link: _Link, phase: int, y: np.ndarray) -> None:
        self.rec.sample(self.t, y, np.concatenate((self.tau_held, link.diag_held)), link.dcols)
        self.plant.step(self.h)
        link.ctrl.step(self.h)
        y_next = self.plant.get(link.pin).copy()
        u = link.ctrl.get(link.cout)
        self.plant.set(self.ptau, u[:link.ntau])  # held over the next period
        self.tau_held = u[:link.ntau].copy()
        link.diag_held = u[link.ntau:].copy()
        link.ctrl.set(link.cin, y_next)

    def _period_gauss_seidel(self, link: _Link, phase: int, y: np.ndarray) -> None:
        u = link.ctrl.get(link.cout)
        self.plant.set(self.ptau, u[:link.ntau])
        self.rec.sample(self.t, y, u, link.dcols)
        self.plant.step(self.h)
        link.ctrl.set(link.cin, self.plant.get(link.pin))
        link.ctrl.step(self.h)
