"""Parameter sweeps on Dask: every case of a sweep file (:mod:`cosim.sweep_spec`) is an
independent task that runs the master on a worker (:mod:`cosim.sweep_case`); the rows are
written as they finish (:mod:`cosim.sweep_store`), and a rerun skips what is done.

The engine is ``dask.distributed``: an existing scheduler (``scheduler="tcp://host:8786"``) or,
by default, a ``LocalCluster`` on 127.0.0.1 with one single-threaded worker process per core.
Workers need the ``cosim`` package, not the client's files: the FMUs and the robot file go to
each worker once, as bytes in a :class:`FileShipper` worker plugin that writes them into the
worker's local directory when it starts (or joins later), and every case of that worker uses
those copies. The FMUs are validated once, on the client, before the first case. The plugin
also holds the worker's :class:`cosim.master.FmuCache`: each FMU is unzipped and its model
description read once per worker process, by its first case; every case then runs the
master's public ``run()`` with that cache (and without validation), on FMU instances of its
own. The plugin is registered under a name of its own for each sweep and removed at the end,
which removes the unzipped FMUs too (as does a worker that closes).

A case's key (what a rerun skips by) is a hash of its scenario, runs, controller parameters,
kept metrics and, for each FMU, its GUID and the SHA-256 of its file: a rebuilt FMU is a new
file, so its cases run again even if its description (and so its GUID) did not change.

Python API::

    from cosim.sweep import run_sweep
    table = run_sweep("scenarios/claim_map.toml", workers=2)   # pandas DataFrame, one row a case
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import signal
import sys
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import dask
import pandas as pd
from distributed import Client, Future, LocalCluster, as_completed, get_worker
from distributed.diagnostics.plugin import WorkerPlugin
from fmpy import read_model_description
from tqdm import tqdm

from cosim import sweep_spec
from cosim.fmu import FmuError
from cosim.master import FmuCache, check_connection, resolve_controller
from cosim.paths import fmu_dir
from cosim.scenario import ScenarioError
from cosim.sweep_case import DONE, LOGGER, CaseOutcome, CaseTask, run_case
from cosim.sweep_spec import Case, SweepError, SweepSpec
from cosim.sweep_store import (
    TAIL,
    CaseStore,
    git_commit,
    package_version,
    status_counts,
    write_bytes_atomic,
    write_json_atomic,
)
from cosim.validation import file_sha256, validate_fmu

log = logging.getLogger(__name__)
#: State-machine events a LocalCluster worker keeps for debugging. They hold the cases' tasks:
#: with Dask's default (1000) a worker grew by about 60 MB over 1000 short cases, with 50 it
#: stays flat. (A worker of an existing cluster keeps its own configuration.)
WORKER_EVENT_LOG = 50


class SweepInterrupted(KeyboardInterrupt):
    """The sweep was interrupted; every finished case is saved (``table``)."""

    def __init__(self, table: pd.DataFrame, counts: dict[str, int]) -> None:
        super().__init__(f"interrupted with {counts.get('pending', 0)} of "
                         f"{counts.get('total', 0)} cases pending")
        self.table = table
        self.counts = counts


# ---- the files a sweep needs, by content ----------------------------------------------------

@dataclass
class FileSet:
    """The FMUs and the robot file of a sweep; a file id is the sha256 of the file's bytes."""

    paths: dict[str, Path] = field(default_factory=dict)   # id -> the client's file
    guids: dict[str, str] = field(default_factory=dict)    # id -> GUID (FMUs)
    _ids: dict[Path, str] = field(default_factory=dict)

    def add(self, path: Path, fmu: bool = True) -> str:
        path = Path(path).resolve()
        if path not in self._ids:
            fid = file_sha256(path)
            self._ids[path] = fid
            self.paths.setdefault(fid, path)
            if fmu:
                self.guids[fid] = read_model_description(str(path)).guid
        return self._ids[path]

    def identity(self, fid: str) -> str | dict[str, str]:
        """What a case's key holds of a file: its content hash, and an FMU's GUID."""
        return {"guid": self.guids[fid], "sha256": fid} if fid in self.guids else fid

    def payload(self) -> dict[str, tuple[str, bytes]]:
        return {fid: (p.name, p.read_bytes()) for fid, p in self.paths.items()}

    def validate(self) -> None:
        """fmpy's validation of every FMU, once per content (:mod:`cosim.validation`; the
        workers then run without it)."""
        for fid, path in self.paths.items():
            if fid in self.guids:
                problems = validate_fmu(path, sha256=fid)
                if problems:
                    raise SweepError(f"{path.name} does not validate: " + "; ".join(problems))

    def manifest(self) -> list[dict[str, str]]:
        return [{"file": str(p), "name": p.name, "sha256": fid,
                 **({"guid": self.guids[fid]} if fid in self.guids else {})}
                for fid, p in self.paths.items()]


class FileShipper(WorkerPlugin):
    """Writes the sweep's files into the worker's local directory when the worker starts (or
    joins); tasks find them by file id in :attr:`paths`, and load the FMUs through
    :attr:`cache`, the worker's own (made at setup, cleaned up at teardown). While it is set
    up, the package's log records on the worker go to the cases' rows only (``warnings``,
    ``first_warning``: :class:`cosim.sweep_case.CaseLog`), not to the worker's output."""

    def __init__(self, files: dict[str, tuple[str, bytes]], name: str) -> None:
        self.name = name
        self.files = files
        self.paths: dict[str, Path] = {}
        self.cache: FmuCache | None = None

    def setup(self, worker: Any) -> None:
        root = Path(worker.local_directory) / "cosim_files"
        for fid, (fname, data) in self.files.items():
            path = root / fid / fname
            if not path.exists() or path.stat().st_size != len(data):
                write_bytes_atomic(data, path)
            self.paths[fid] = path
        self.cache = FmuCache(validate=False)  # validated on the client
        _quiet(+1)

    def teardown(self, worker: Any) -> None:
        _quiet(-1)
        if self.cache is not None:
            self.cache.cleanup()


_QUIET = {"plugins": 0, "propagate": True}   # the process's plugins set up, what they changed
_QUIET_LOCK = threading.Lock()


def _quiet(change: int) -> None:
    """While a plugin is set up in this process, the package's records do not propagate to
    the process's root handlers (the cases' CaseLog keeps them); the last teardown restores
    the logger as it was."""
    logger = logging.getLogger(LOGGER)
    with _QUIET_LOCK:
        if change > 0 and _QUIET["plugins"] == 0:
            _QUIET["propagate"] = logger.propagate
            logger.propagate = False
        _QUIET["plugins"] = max(0, _QUIET["plugins"] + change)
        if change < 0 and _QUIET["plugins"] == 0:
            logger.propagate = bool(_QUIET["propagate"])


def run_on_worker(task: CaseTask, plugin: str) -> CaseOutcome:
    """The Dask task of one case."""
    worker = get_worker()
    shipper: FileShipper = worker.plugins[plugin]
    out = run_case(task, shipper.paths, shipper.cache)
    out.row["worker"] = str(worker.address)
    return out


# ---- from cases to tasks --------------------------------------------------------------------

def _hash(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass
class Plan:
    """The sweep made concrete on the client: one entry per case, with its key and either its
    task or why it is invalid."""

    spec: SweepSpec
    files: FileSet
    cases: list[Case]
    keys: list[str]
    tasks: list[CaseTask | None]
    invalid: dict[str, str]                  # key -> reason
    robot: str = ""

    def identity(self) -> pd.DataFrame:
        """case_id, study, the axis values, key: one row per case, in order."""
        axes = self.spec.axis_order
        rows = [{"case_id": c.id, "study": c.study, **{a: c.values.get(a) for a in axes},
                 "key": k} for c, k in zip(self.cases, self.keys, strict=True)]
        return pd.DataFrame(rows, columns=["case_id", "study", *axes, "key"])


def plan(spec: SweepSpec, plant_fmu: str | Path | None = None,
         keep_series: bool = False) -> Plan:
    """Resolve every case: its scenario, its FMUs (by file id), its key."""
    files = FileSet()
    plant = Path(plant_fmu) if plant_fmu else fmu_dir() / "space_robot_plant.fmu"
    if not plant.exists():
        raise SweepError(f"plant FMU not found: {plant} (build the FMUs: bash "
                         "scripts/build_fmus.sh)")
    plant_id = files.add(plant)
    robot_id = files.add(spec.base_scenario.robot, fmu=False)
    every = max(1, round(spec.output_interval / spec.base_scenario.period))
    common = {"runs": spec.runs, "plant": files.identity(plant_id),
              "metrics": spec.metrics,
              "reach": spec.reach_tolerance if spec.check_reach else None}
    out = Plan(spec, files, spec.cases(), [], [], {}, robot_id)
    for case in out.cases:
        try:
            resolved = spec.resolve(case)
        except ScenarioError as e:
            key = _hash({**common, "invalid": case.values, "base": spec.base})
            out.keys.append(key)
            out.tasks.append(None)
            out.invalid[key] = str(e)
            continue
        scn = resolved.scenario
        if files.add(scn.robot, fmu=False) != robot_id:
            raise SweepError(f"case {case.id}: every case must use the same robot file")
        controllers: dict[str, dict[int, str]] = {}
        for run in spec.runs:
            controllers[run] = {}
            swap = resolved.controllers[run]
            for i, ph in enumerate(scn.runs[run], start=1):
                name = swap.get(i, swap.get(0, ph.controller))
                try:
                    controllers[run][i] = files.add(resolve_controller(name))
                except FileNotFoundError as e:
                    raise SweepError(f"case {case.id}: {e}") from None
        data = {**scn.data, "robot": spec.base_scenario.robot.name}
        key = _hash({**common, "scenario": data, "robot": robot_id,
                     "controllers": {r: {str(i): files.identity(f) for i, f in c.items()}
                                     for r, c in controllers.items()},
                     "parameters": {r: {str(i): v for i, v in ps.items()}
                                    for r, ps in resolved.phase_parameters.items()}})
        out.keys.append(key)
        out.tasks.append(CaseTask(
            key=key, scenario=data, robot=robot_id, runs=tuple(spec.runs), plant=plant_id,
            controllers=controllers, phase_parameters=resolved.phase_parameters,
            metrics=tuple(spec.metrics),
            reach_tolerance=spec.reach_tolerance if spec.check_reach else None,
            keep_series=keep_series, output_every=every))
    return out


def check_connections(p: Plan) -> None:
    """Up-front, before any case runs: every controller of every run connects to the plant
    (:func:`cosim.master.check_connection`) and has the parameters the axes set."""
    checked: set[tuple[str, str, tuple[str, ...]]] = set()
    with FmuCache(validate=False) as cache:  # validated by FileSet.validate
        for t in p.tasks:
            if t is None:
                continue
            for run, phases in t.controllers.items():
                for i, fid in phases.items():
                    params = t.phase_parameters.get(run, {})
                    names = tuple(sorted({**params.get(0, {}), **params.get(i, {})}))
                    if (t.plant, fid, names) in checked:
                        continue
                    checked.add((t.plant, fid, names))
                    plant, ctrl = (cache.get(p.files.paths[f]) for f in (t.plant, fid))
                    try:
                        check_connection(plant, ctrl)
                    except FmuError as e:
                        raise SweepError(f"run {run}, phase {i}: {e}") from None
                    missing = [n for n in names if n not in ctrl.variables]
                    if missing:
                        raise SweepError(f"run {run}, phase {i}: {ctrl.path.name} has no "
                                         f"parameter(s) {missing}")


def check_metrics(spec: SweepSpec, row: dict[str, Any]) -> None:
    """The file's metric patterns, extremes and maps against the first finished case's row."""
    from fnmatch import fnmatchcase

    names = [k for k in row if k not in ("key", "status", "reason", *TAIL)]
    for pat in spec.metrics:
        if not any(fnmatchcase(n, pat) for n in names):
            raise SweepError(f"sweep.metrics: {pat!r} matches no metric")
    for what, wanted in [("sweep.extremes", spec.extremes),
                         *[(f"map[{i + 1}].z", [m.z]) for i, m in enumerate(spec.maps)]]:
        missing = [m for m in wanted if m not in names]
        if missing:
            raise SweepError(f"{what}: {missing} is not among the kept metrics")
    clash = sorted(set(spec.axis_order) & set(names))
    if clash:
        raise SweepError(f"axis name(s) {clash} are also metric names; rename the axes")


# ---- the engine -----------------------------------------------------------------------------

@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Client]:
    """A client of an existing scheduler (waiting for ``workers`` to join), or of a new
    LocalCluster on 127.0.0.1 with ``workers`` (default: one per core) single-threaded worker
    processes."""
    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            if workers:
                client.wait_for_workers(workers, timeout=120)
            yield client
        finally:
            client.close(timeout=10)
        return
    n = workers or os.cpu_count() or 1
    with dask.config.set({"distributed.admin.low-level-log-length": WORKER_EVENT_LOG}):
        # no dashboard; the scheduler's HTTP server (health, metrics) on a free port of
        # 127.0.0.1, not on 8787, which another cluster may hold
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None,
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                               silence_logs=logging.ERROR)
    client = Client(cluster)
    try:
        yield client
    finally:
        try:
            client.close(timeout=10)
        finally:
            cluster.close(timeout=10)


class _Run:
    """The loop over pending cases: a bounded window of tasks in flight, rows stored as they
    finish, a progress bar."""

    def __init__(self, client: Client, plugin: str, store: CaseStore,
                 pending: list[CaseTask], bar: tqdm, spec: SweepSpec) -> None:
        self.spec = spec
        self.checked = False
        self.client = client
        self.plugin = plugin
        self.store = store
        self.queue = list(reversed(pending))
        self.bar = bar
        self.inflight: dict[Future, CaseTask] = {}
        self.counts: dict[str, int] = {}

    def _window(self) -> int:
        return 2 * max(1, sum(self.client.nthreads().values())) + 2

    def _submit(self, ac: as_completed, n: int) -> None:
        for _ in range(n):
            if not self.queue:
                return
            task = self.queue.pop()
            fut = self.client.submit(run_on_worker, task, self.plugin, pure=False,
                                     key=f"cosim-case-{task.key}-{uuid.uuid4().hex[:8]}")
            self.inflight[fut] = task
            ac.add(fut)

    def _collect(self, fut: Future) -> None:
        task = self.inflight.pop(fut)
        try:
            out: CaseOutcome = fut.result()
        except Exception as e:  # noqa: BLE001 - the task never finished: its row says why
            out = CaseOutcome({"key": task.key, "status": "lost",
                               "reason": f"{type(e).__name__}: {e}", "worker": ""})
        status = out.row["status"]
        if not self.checked and status in ("ok", "not_reached"):
            check_metrics(self.spec, out.row)
            self.checked = True
        for run, data in out.series.items():
            self.store.write_series(task.key, run, data)
        self.store.add(out.row)
        self.counts[status] = self.counts.get(status, 0) + 1
        self.bar.set_postfix(self.counts, refresh=False)
        self.bar.update(1)
        fut.release()

    def run(self) -> None:
        ac = as_completed()
        self._submit(ac, self._window())
        done = 0
        for fut in ac:
            self._collect(fut)
            done += 1
            window = self._window() if done % 20 == 0 else None
            self._submit(ac, 1 if window is None else max(0, window - len(self.inflight)))

    def cancel(self) -> None:
        try:
            self.client.cancel(list(self.inflight), force=True)
        except Exception as e:  # noqa: BLE001 - the cluster may be going down already
            log.debug("cancel: %s", e)


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """In the main thread, SIGTERM interrupts the sweep like SIGINT (finished cases kept)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@contextmanager
def _no_interrupts() -> Iterator[None]:
    """While the results are written: a second Ctrl-C must not leave them half done."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _manifest(p: Plan, started: str, status: str, counts: dict[str, int],
              extra: dict[str, Any]) -> dict[str, Any]:
    spec = p.spec
    return {
        "sweep": {"name": spec.name, "file": str(spec.path) if spec.path else None,
                  "sha256": spec.sha256, "set": spec.fixed, "description": spec.description},
        "scenario": {"file": str(spec.scenario_path),
                     "sha256": _hash({"data": spec.base, "robot": p.robot})},
        "files": p.files.manifest(),
        "fmu_guids": {p.files.paths[f].name: g for f, g in p.files.guids.items()},
        "package": {"name": "space-robot-cosim", "version": package_version()},
        "git": git_commit(),
        "python": sys.version.split()[0], "dask": dask.__version__,
        "command": sys.argv, "started": started,
        "finished": datetime.now(UTC).isoformat(timespec="seconds") if status != "running"
        else None,
        "status": status, "cases": counts, **extra,
    }


def _pending(p: Plan, store: CaseStore, fresh: bool, retry_failed: bool) -> list[CaseTask]:
    """The cases to run: not done yet (each key once). Invalid cases become rows at once."""
    stored = {} if fresh else store.statuses()
    done_statuses = DONE - {"failed"} if retry_failed else DONE
    for key, reason in p.invalid.items():
        if stored.get(key) != "invalid":
            store.add({"key": key, "status": "invalid", "reason": reason, "worker": ""})
    store.flush()
    done = {k for k in p.keys if k in p.invalid or stored.get(k) in done_statuses}
    return list({t.key: t for t in p.tasks if t is not None and t.key not in done}.values())


def _execute(p: Plan, store: CaseStore, pending: list[CaseTask], bar: tqdm,
             scheduler: str | None, workers: int | None, extra: dict[str, Any]) -> str:
    """Run the pending cases on Dask: 'complete', or 'interrupted' (Ctrl-C, SIGTERM)."""
    with _sigterm_as_interrupt(), dask_client(scheduler, workers) as client:
        extra["workers"] = len(client.scheduler_info().get("workers", {}))
        # a name of this sweep's own: another sweep on the cluster has its own plugin and cache
        plugin = f"cosim-files-{_hash(sorted(p.files.paths))}-{uuid.uuid4().hex[:8]}"
        client.register_plugin(FileShipper(p.files.payload(), plugin), name=plugin)
        loop = _Run(client, plugin, store, pending, bar, p.spec)
        try:
            loop.run()
        except KeyboardInterrupt:
            with _no_interrupts():
                store.flush()
                loop.cancel()
            return "interrupted"
        finally:
            with _no_interrupts(), contextlib.suppress(Exception):  # the cluster may be gone
                client.unregister_worker_plugin(plugin)  # the workers' teardown: their caches
    return "complete"


def _finish(p: Plan, store: CaseStore, status: str, started: str, extra: dict[str, Any]
            ) -> tuple[pd.DataFrame, dict[str, int]]:
    """Write the case table and the manifest (a second Ctrl-C waits until they are)."""
    with _no_interrupts():
        store.flush()
        table = store.table(p.identity())
        store.write_table(table)
        counts = status_counts(table["status"], len(p.cases))
        write_json_atomic(_manifest(p, started, status, counts, extra),
                          store.out / "manifest.json")
    return table, counts


def run_sweep(sweep: str | Path | SweepSpec, *, out: str | Path | None = None,
              scheduler: str | None = None, workers: int | None = None,
              overrides: Sequence[str] = (), keep_series: bool = False,
              retry_failed: bool = False, fresh: bool = False,
              plant_fmu: str | Path | None = None, progress: bool = True,
              outputs: bool = True) -> pd.DataFrame:
    """Run a sweep; returns the case table (one row per finished case).

    Cases whose key is already in ``out`` are skipped (``retry_failed``: except the failed
    ones; ``fresh``: none). On Ctrl-C (or SIGTERM) the finished cases are written and
    :class:`SweepInterrupted` is raised. ``outputs``: draw the file's maps and extremes."""
    spec = sweep if isinstance(sweep, SweepSpec) else sweep_spec.load(sweep, list(overrides))
    out_dir = Path(out) if out else spec.out or Path("sweeps") / spec.name
    t0 = time.perf_counter()
    started = datetime.now(UTC).isoformat(timespec="seconds")
    p = plan(spec, plant_fmu, keep_series)
    p.files.validate()
    check_connections(p)
    store = CaseStore(out_dir)
    pending = _pending(p, store, fresh, retry_failed)
    extra: dict[str, Any] = {"scheduler": scheduler or "LocalCluster", "out": str(out_dir)}
    write_json_atomic(_manifest(p, started, "running", {}, extra), out_dir / "manifest.json")
    status = "complete"
    unique = len(set(p.keys))
    bar = tqdm(total=unique, initial=unique - len(pending), desc=spec.name, unit="case",
               disable=not progress)
    try:
        if pending:
            status = _execute(p, store, pending, bar, scheduler, workers, extra)
    except KeyboardInterrupt:
        status = "interrupted"
    except BaseException:
        status = "error"
        raise
    finally:
        bar.close()
        extra["wall_time_s"] = round(time.perf_counter() - t0, 3)
        table, counts = _finish(p, store, status, started, extra)
    if status == "interrupted":
        raise SweepInterrupted(table, counts)
    store.compact()
    if outputs:
        from cosim.sweep_report import write_outputs

        write_outputs(spec, table, out_dir)
    return table
