"""One case of a sweep, as it runs on a worker: the master's public :func:`cosim.master.run` for
each of the case's runs, with the FMUs the worker has loaded (its :class:`cosim.master.FmuCache`),
then one row of metrics.

A case is plain data (:class:`CaseTask`): the scenario's validated data, the runs, and the FMUs
and the robot file by *file id* (the sha256 of their bytes), which the worker maps to its own
copies (:mod:`cosim.sweep` ships them). Nothing here reads the client's file system.

Metrics (names ``RUN.PHASE.COLUMN`` for every column of :func:`cosim.summary.summarize`, per run
and phase and for ``all``; plus these):

- ``RUN.all.rw_{x,y,z}_tau_sq_int_N2m2s``: integral of the squared torque of each reaction
  wheel (the last three joints, eq. (24) order: about the base x = roll, y = pitch, z = yaw
  axes). Exact for the zero-order-hold torques. With the base attitude held, the wheels take
  what the arms leave of the reaction on the base.
- with both an ``individual`` and a ``coordinated`` run: ``E_abs_ratio`` and
  ``tau_sq_ratio`` (coordinated / individual, whole runs), ``phase1_below_fraction`` (the
  fraction of the common time at which phase I's abs(tau) is below the individual one,
  :func:`cosim.report.torque_below`) and ``arm2_approach_m`` (how much closer hand 2 came to
  its grasp point over phase I; negative: it moved away, :func:`cosim.report.arm2_motion`).
"""

from __future__ import annotations

import contextlib
import fnmatch
import io
import logging
import math
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cosim import master
from cosim import scenario as scenario_mod
from cosim.jobs import decimate
from cosim.master import FmuCache, RunError, RunResult
from cosim.report import arm2_motion, torque_below_norms
from cosim.summary import REDUCED, columns_array, row_norms, summary_rows, torque_columns

#: The status of a case row. ``ok``: every run finished and every hand ended at its grasp point;
#: ``not_reached``: the runs finished, a hand did not (reason says which); ``failed``: a run
#: failed (CVODE error, divergence, a refused parameter: the reason is the error); ``invalid``:
#: the scenario refused the case's values; ``lost``: the task never finished (its worker died).
STATUSES = ("ok", "not_reached", "failed", "invalid", "lost")
#: A rerun of the sweep skips cases with these statuses (their result would be the same).
DONE = frozenset({"ok", "not_reached", "failed", "invalid"})
DERIVED = ("E_abs_ratio", "tau_sq_ratio", "phase1_below_fraction", "arm2_approach_m")
_NOT_METRICS = {"run", "phase"}
#: the package's logger, the parent of the master's and the FMUs' (cosim.fmu)
LOGGER = "cosim"
_WHEELS = ("x", "y", "z")
WHEEL_METRICS = tuple(f"rw_{a}_tau_sq_int_N2m2s" for a in _WHEELS)
#: the columns :func:`cosim.report.arm2_motion` reads
_ARM2 = [f"{v}[{i}]" for v in ("hand1.r", "hand2.r", "grasp2.r") for i in (1, 2, 3)]


@dataclass(frozen=True)
class CaseTask:
    """Everything a worker needs for one case."""

    key: str
    scenario: dict[str, Any]                  # validated data; robot = the URDF's file name
    robot: str                                # file id of the robot URDF
    runs: tuple[str, ...]
    plant: str                                # file id of the plant FMU
    controllers: dict[str, dict[int, str]]    # run -> phase (1-based) -> controller file id
    phase_parameters: dict[str, dict[int, dict[str, Any]]]   # run -> phase -> name -> value
    metrics: tuple[str, ...] = ()             # fnmatch patterns; () = every metric
    reach_tolerance: float | None = 1e-3      # m; None: no reach check
    keep_series: bool = False
    output_every: int = 10                    # rows of the kept series: every n-th step


class CaseLog(logging.Handler):
    """The warnings (and worse) logged while a case runs, by the FMUs (:mod:`cosim.fmu_log`)
    and the master, in the thread that runs it: its row's ``warnings`` (how many) and
    ``first_warning``."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.thread = threading.get_ident()
        self.messages: list[str] = []
        self.levels: list[int] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.thread == self.thread:
            self.messages.append(record.getMessage())
            self.levels.append(record.levelno)

    def errors_since(self, k: int) -> list[str]:
        """The errors logged after the first k messages (an FMU's account of a failure)."""
        return [m for m, lv in zip(self.messages[k:], self.levels[k:], strict=True)
                if lv >= logging.ERROR]

    @contextlib.contextmanager
    def attached(self) -> Iterator[CaseLog]:
        logger = logging.getLogger(LOGGER)
        logger.addHandler(self)
        try:
            yield self
        finally:
            logger.removeHandler(self)

    def columns(self) -> dict[str, Any]:
        first = self.messages[0] if self.messages else ""
        return {"warnings": len(self.messages),
                "first_warning": first if len(first) <= 500 else first[:497] + "..."}


@dataclass
class CaseOutcome:
    """A case's row (status, reason, metrics; wall_time_s: the whole case on its worker,
    run_wall_s: inside the master's runs, fmu_time_s: in FMU calls, fmu_loads: the FMU files
    the case loaded, 0 when its worker had them all already; a worker of several threads counts
    the loads of the cases beside it too) and, if asked for, its series (Parquet bytes per
    run)."""

    row: dict[str, Any]
    series: dict[str, bytes] = field(default_factory=dict)


def _torques(result: RunResult) -> list[str]:
    return torque_columns(result.table.columns.tolist())


def wheel_metrics(result: RunResult) -> dict[str, float]:
    """:data:`WHEEL_METRICS` of a whole run (each sum exactly rounded)."""
    tab = columns_array(result, _torques(result)[-3:], 0, len(result.table) - 1)
    h = float(result.meta.get("period", math.nan))
    sq = [math.fsum(np.square(tab[:, k]).tolist()) * h for k in range(tab.shape[1])]
    return {f"rw_{a}_tau_sq_int_N2m2s": float(v) for a, v in zip(_WHEELS, sq, strict=True)}


Wanted = Callable[[str], bool]


def kept(patterns: tuple[str, ...]) -> Wanted:
    """Whether a metric of that name is kept: it matches one of the patterns (every one for
    none)."""
    return lambda name: not patterns or any(fnmatch.fnmatchcase(name, p) for p in patterns)


EVERY = kept(())


def run_metrics(result: RunResult, wanted: Wanted = EVERY) -> dict[str, Any]:
    """Every summary column of every phase (and 'all') of a run, as ``RUN.PHASE.COLUMN``, and
    the reaction wheels' integrals; what no ``wanted`` metric needs is not computed (the
    summary's reductions, the wheels'): those metrics are NaN or absent."""
    phases = [p.name for p in result.phases] + ["all"]

    def needed(columns: Iterable[str]) -> bool:
        return any(wanted(f"{result.name}.{ph}.{c}") for ph in phases for c in columns)

    out: dict[str, Any] = {}
    for row in summary_rows(result, reduced=needed(REDUCED)):
        prefix = f"{result.name}.{row['phase']}."
        out.update({prefix + k: v for k, v in row.items() if k not in _NOT_METRICS})
    if any(wanted(f"{result.name}.all.{n}") for n in WHEEL_METRICS):
        out.update({f"{result.name}.all.{k}": v for k, v in wheel_metrics(result).items()})
    return out


def _times_and_norms(result: RunResult, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows [a, b): the time and abs(tau) (as :func:`cosim.summary.torque_norm`)."""
    block = columns_array(result, ["time", *_torques(result)], a, b)
    return block[:, 0], row_norms(block[:, 1:])


def derived_metrics(ind: RunResult, coo: RunResult, m: Mapping[str, Any],
                    wanted: Wanted = EVERY) -> dict[str, float]:
    """Coordinated against individual (see the module doc), those ``wanted``."""
    p1 = coo.phases[0]
    out: dict[str, float] = {}
    if wanted("E_abs_ratio"):
        out["E_abs_ratio"] = m["coordinated.all.E_abs_J"] / m["individual.all.E_abs_J"]
    if wanted("tau_sq_ratio"):
        out["tau_sq_ratio"] = (m["coordinated.all.tau_sq_int_N2m2s"]
                               / m["individual.all.tau_sq_int_N2m2s"])
    if wanted("phase1_below_fraction"):
        out["phase1_below_fraction"], _ = torque_below_norms(
            *_times_and_norms(ind, 0, len(ind.table) - 1),
            *_times_and_norms(coo, p1.row_start, p1.row_end))
    if wanted("arm2_approach_m"):
        # arm 2's motion needs the phase's first and last rows (its final row left out)
        ends = columns_array(coo, _ARM2, p1.row_start, p1.row_end, rows=[0, -1])
        out["arm2_approach_m"] = arm2_motion(pd.DataFrame(ends, columns=_ARM2)).approach
    return out


def select(metrics: Mapping[str, Any], patterns: tuple[str, ...]) -> dict[str, Any]:
    """The metrics whose names match any pattern (all of them for no pattern)."""
    wanted = kept(patterns)
    return {k: v for k, v in metrics.items() if wanted(k)}


def _not_reached(metrics: Mapping[str, Any], runs: tuple[str, ...], tol: float) -> str:
    """'' if every hand ended within tol of its grasp point, else which did not."""
    misses = []
    for run in runs:
        for hand in (1, 2):
            d = metrics.get(f"{run}.all.final_hand{hand}_to_grasp{hand}_m", math.nan)
            if not d <= tol:
                misses.append(f"{run}: hand {hand} ends {d:.3g} m from its grasp point")
    return "; ".join(misses)


def _series(result: RunResult, every: int) -> bytes:
    buf = io.BytesIO()
    decimate(result, every).to_parquet(buf, index=False)
    return buf.getvalue()


def run_case(task: CaseTask, files: Mapping[str, Path], cache: FmuCache | None = None
             ) -> CaseOutcome:
    """Run a case's runs with the FMUs in ``files`` (file id -> local path), loaded through
    ``cache`` (the caller's, kept loaded; None: loaded for this case and removed after it);
    never raises for a failing run: the row says what happened."""
    if cache is None:
        with FmuCache(validate=False) as own:
            return run_case(task, files, own)
    with CaseLog().attached() as said:
        out = _run_case(task, files, cache, said)
    out.row.update(said.columns())
    return out


def _run_case(task: CaseTask, files: Mapping[str, Path], cache: FmuCache,
              said: CaseLog) -> CaseOutcome:
    t0 = time.perf_counter()
    loads = cache.loads
    robot = files[task.robot]
    data = {**task.scenario, "robot": robot.name}
    scn = scenario_mod.validate(data, path=robot.parent / "scenario.toml")
    results: dict[str, RunResult] = {}
    metrics: dict[str, Any] = {}
    errors: list[str] = []
    series: dict[str, bytes] = {}
    run_wall = fmu_time = 0.0
    wanted = kept(task.metrics)
    for run in task.runs:
        controllers = {i: files[f] for i, f in task.controllers[run].items()}
        mark = len(said.messages)
        try:
            res = master.run(scn, run, plant_fmu=files[task.plant], controllers=controllers,
                             phase_parameters=task.phase_parameters.get(run, {}),
                             progress=False, cache=cache)
        except RunError as e:
            logged = said.errors_since(mark)  # e.g. the plant's integrator on why it stopped
            errors.append(f"{run}: {e}" + (f" ({'; '.join(logged[:2])})" if logged else ""))
            if task.keep_series and len(e.result.table):
                series[f"{run}.failed"] = _series(e.result, task.output_every)
            continue
        except Exception as e:  # noqa: BLE001 - any error of a case is its row's reason
            errors.append(f"{run}: {type(e).__name__}: {e}")
            continue
        results[run] = res
        run_wall += res.wall_time
        fmu_time += res.fmu_time
        metrics.update(run_metrics(res, wanted))
        if task.keep_series:
            series[run] = _series(res, task.output_every)
    if {"individual", "coordinated"} <= set(results):
        metrics.update(derived_metrics(results["individual"], results["coordinated"], metrics,
                                       wanted))
    status, reason = "ok", ""
    if errors:
        status, reason = "failed", "; ".join(errors)
    elif task.reach_tolerance is not None:
        reason = _not_reached(metrics, task.runs, task.reach_tolerance)
        status = "not_reached" if reason else "ok"
    row = {"key": task.key, "status": status, "reason": reason,
           **select(metrics, task.metrics),
           "wall_time_s": time.perf_counter() - t0, "run_wall_s": run_wall,
           "fmu_time_s": fmu_time, "fmu_loads": cache.loads - loads}
    return CaseOutcome(row, series)
