"""Run scenarios and write their results: CSV tables, summary, figures, report, manifest.

One invocation, one folder: every run is planned and checked before the first one starts
(:func:`run_all`); the runs' files are written into a staging folder and published whole
(:class:`cosim.results.Staging`) with a ``manifest.json`` (:mod:`cosim.manifest`). A run that
fails or is interrupted (SIGINT) ends the invocation: the runs completed before it are written
as usual, it leaves ``<run>.failed.csv`` (the rows it computed, a header only if none) and
``<run>.failed.phases.csv`` with the reason, later runs are not started, and the error is
raised after the folder is published.

Memory stays bounded: a run's table that exceeds the memory limit is kept on disk
(:mod:`cosim.tables`), and the CSV files and the summary read the tables in chunks of rows.
Before anything runs, the files the invocation writes and the tables kept on disk must fit on
the results folder's file system (:func:`cosim.checks.check_space`).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cosim import columns, manifest, tables
from cosim.background import Background
from cosim.checks import check_phase_numbers, check_space, rows_every, space_needed
from cosim.couplings import DEFAULT_COUPLING
from cosim.master import (
    FmuCache,
    PhaseRecord,
    PlannedRun,
    RunError,
    RunInterrupted,
    RunResult,
    plan,
)
from cosim.report import paper_report
from cosim.results import (
    ResultsFolderError,
    Staging,
    check_folder,
    write_csv_atomic,
    write_csv_chunks_atomic,
    write_text_atomic,
)
from cosim.scenario import Scenario
from cosim.scene import Run as DrawnRun
from cosim.scene import from_result
from cosim.summary import summarize, to_markdown

__all__ = ["decimate", "decimated", "rows_every", "run", "run_all", "run_and_write",
           "write_run", "write_text_atomic"]


def decimated(result: RunResult, every: int) -> Iterator[pd.DataFrame]:
    """Every n-th row, plus each phase's first row and the final row, chunk by chunk of the
    table (an empty table as it is)."""
    df = result.table
    n = len(df)
    if not n:
        yield df
        return
    marks = np.array(sorted({n - 1} | {r for p in result.phases
                                       for r in (p.row_start, p.row_end) if r < n}))
    for a, b in tables.row_chunks(0, n):
        rows = np.arange(a, b)
        yield df.iloc[a:b][(rows % max(every, 1) == 0) | np.isin(rows, marks)]


def decimate(result: RunResult, every: int) -> pd.DataFrame:
    """The rows of :func:`decimated` in one table."""
    return pd.concat(list(decimated(result, every)))


def write_run(result: RunResult, out_dir: Path, every: int, failed: bool = False) -> Path:
    """``<run>.csv`` (every n-th row) and ``<run>.phases.csv``; a failed run's as
    ``<run>.failed.csv`` (a header only if it computed no row) and ``<run>.failed.phases.csv``
    (a row with its status even if no phase started)."""
    name = f"{result.name}.failed" if failed else result.name
    path = out_dir / f"{name}.csv"
    write_csv_chunks_atomic(decimated(result, every), path, float_format="%.12g")
    phases = pd.DataFrame([asdict(p) for p in result.phases],
                          columns=[f.name for f in fields(PhaseRecord)])
    if failed and not len(phases):
        phases.loc[0] = [np.nan] * len(phases.columns)
    if len(phases):
        phases.insert(0, "status", result.status)
        write_csv_atomic(phases, out_dir / f"{name}.phases.csv", float_format="%.12g")
    return path


def write_run_extras(drawn: DrawnRun, out_dir: Path, also: dict[str, str] | None = None
                     ) -> list[Path]:
    """A run's sidecar and figures (whatever its name); ``also``: its snapshot figure under
    other names and titles too (:func:`paper_copies`)."""
    from cosim import plots  # matplotlib only where something is drawn

    side = out_dir / f"{drawn.name}.columns.json"
    write_text_atomic(columns.to_json(drawn.info), side)
    return [side, *plots.run_figures(drawn, out_dir, also)]


@dataclass
class _Outcome:
    """What the runs of an invocation came to."""

    results: dict[str, RunResult] = field(default_factory=dict)   # the completed runs
    status: dict[str, str] = field(default_factory=dict)          # every run's status
    error: RunError | None = None       # why the invocation ended early
    failed: RunResult | None = None     # what the run that failed computed


def _not_started(name: str, status: str) -> RunResult:
    return RunResult(name, pd.DataFrame(), [], status=status)


def _do_runs(jobs: Mapping[str, Callable[[], RunResult]],
             completed: Callable[[RunResult], None]) -> _Outcome:
    """Do the runs in order until one fails or SIGINT arrives; ``completed`` gets each run that
    completes as soon as it has (SIGINT there ends the invocation, the run stays completed;
    another error of it, e.g. a full disk, is raised)."""
    out = _Outcome(status=dict.fromkeys(jobs, "not run"))
    for name, job in jobs.items():
        computed: RunResult | None = None
        try:
            result = job()
        except RunError as e:
            error, computed, status = e, e.result, e.result.status
        except KeyboardInterrupt:
            status = "interrupted: SIGINT before it started"
            error = RunInterrupted(f"interrupted before run '{name}' started",
                                   _not_started(name, status))
        except Exception as e:  # noqa: BLE001 - ends the invocation; the completed runs stay
            status = f"failed: {e}"
            error = RunError(f"run '{name}' failed before it started: {e}",
                             _not_started(name, status))
        else:
            out.results[name], out.status[name] = result, "ok"
            try:
                completed(result)
            except KeyboardInterrupt:
                out.error = RunInterrupted(f"interrupted while run '{name}''s files were "
                                           "written", _not_started(name, "interrupted"))
                break
            continue
        out.status[name], out.error, out.failed = status, error, computed
        break
    return out


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[list[int]]:
    """SIGINT while the results are written is kept until they are published (the list gets
    an entry); a second SIGINT abandons the writing (KeyboardInterrupt: nothing published)."""
    got: list[int] = []
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield got
        return

    def handler(signum: int, frame: Any) -> None:
        if got:
            raise KeyboardInterrupt
        got.append(signum)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield got
    finally:
        signal.signal(signal.SIGINT, previous)


RunExtras = Callable[[RunResult, Path], None]


@dataclass(frozen=True)
class Extras:
    """What is written from the completed runs together: ``write(results, summary, folder)``
    with the results of ``runs`` (all of them if empty), only when every one of those
    completed. ``early``: its files that a run's extras write beforehand (drawn with that
    run's own); they are removed when it is not written."""

    write: Callable[[dict[str, RunResult], pd.DataFrame, Path], None]
    runs: tuple[str, ...] = ()
    early: tuple[str, ...] = ()

    def written(self, results: Mapping[str, RunResult]) -> bool:
        return bool(results) and set(self.runs or results) <= set(results)


#: A table goes to the background workers only while its bytes are at most this fraction of the
#: memory limit (cosim.tables.memory_limit): each task that draws it gets a copy of it (pickled
#: here, unpickled in a worker), which the limit does not count. A bigger one is written and
#: drawn in this process.
SEND_FRACTION = 1 / 16


def _here(results: Sequence[RunResult]) -> bool:
    """Whether the tasks of these results stay in this process (:data:`SEND_FRACTION`)."""
    sent = sum(int(r.table.memory_usage(index=False).sum()) for r in results)
    return any(_on_disk(r) for r in results) or sent > SEND_FRACTION * tables.memory_limit()


def _submit_completed(background: Background, result: RunResult, folder: Path, every: int,
                      run_extras: Sequence[RunExtras]) -> None:
    """A completed run's CSV (decimated here: only those rows go to the worker) and each of
    ``run_extras(result, folder)``, as tasks of their own; a table on disk (beyond the memory
    limit, :mod:`cosim.tables`) is not sent: its tasks run here."""
    here = _here([result])
    rows = result if here else replace(result, table=decimate(result, every))
    background.submit(partial(write_run, rows, folder, every if here else 1), here)
    for extra in run_extras:
        background.submit(partial(extra, result, folder), here)


def _on_disk(result: RunResult) -> bool:
    return bool(result.meta.get("table_on_disk"))


def _write_all(outcome: _Outcome, folder: Path, every: int, extras: Sequence[Extras],
               background: Background) -> pd.DataFrame:
    """What needs every run: the failed run's table, the summary and (in the background)
    ``extras``."""
    if outcome.failed is not None:
        write_run(outcome.failed, folder, every, failed=True)
    if not outcome.results:
        return pd.DataFrame()
    summary = pd.concat([summarize(r) for r in outcome.results.values()], ignore_index=True)
    write_csv_atomic(summary, folder / "summary.csv", float_format="%.6g")
    write_text_atomic(to_markdown(summary), folder / "summary.md")
    for extra in extras:
        if not extra.written(outcome.results):
            continue
        results = {n: outcome.results[n] for n in extra.runs or outcome.results}
        background.submit(partial(extra.write, results, summary, folder),
                          _here(list(results.values())))
    return summary


def run_and_write(jobs: Mapping[str, Callable[[], RunResult]], out_dir: Path, every: int, *,
                  extras: Sequence[Extras] = (), run_extras: Sequence[RunExtras] = (),
                  warm: tuple[str, ...] = (), inputs: dict[str, Any] | None = None
                  ) -> tuple[dict[str, RunResult], pd.DataFrame]:
    """Do the runs (name -> a function that runs it), then publish one folder (module doc):
    one CSV per completed run (every n-th step) and each of ``run_extras(result, folder)``,
    written by worker processes while the next run simulates (:mod:`cosim.background`;
    ``warm``: the modules the workers import while they wait), the summary, each of
    ``extras(results, summary, folder)`` (by the workers too) and ``manifest.json``
    (``inputs``: what the invocation was given). The extras must be picklable (partials of
    module functions). A failed or interrupted run raises its :class:`RunError` once the
    folder is published."""
    target = check_folder(out_dir)
    started = manifest.now()
    try:
        with Staging(target) as staging, Background(warm) as background:
            outcome = _do_runs(jobs, partial(_submit_completed, background,
                                             folder=staging.path, every=every,
                                             run_extras=run_extras))
            with _sigint_deferred() as sigint:
                summary = _write_all(outcome, staging.path, every, extras, background)
                background.wait()
                _complete_tables(outcome, staging.path, every, background.lost_worker)
                for name in {n for x in extras if not x.written(outcome.results)
                             for n in x.early}:
                    (staging.path / name).unlink(missing_ok=True)
                manifest.write(staging.path, inputs or {}, outcome.status,
                               [*outcome.results.values(),
                                *([outcome.failed] if outcome.failed is not None else [])],
                               started, str(outcome.error) if outcome.error else None)
                staging.publish()
    except ResultsFolderError:
        raise
    except OSError as e:
        where = f": {e.filename}" if e.filename else ""
        raise OSError(e.errno, f"writing the results failed ({e.strerror or e}{where}); "
                      f"{target} is unchanged") from e
    if outcome.error is not None:
        e = outcome.error
        kept = ", ".join(f"{n}.csv" for n in outcome.results)
        left = (f"{e.result.name}.failed.csv" if outcome.failed is not None
                else "" if e.result.name in outcome.results else "no table")
        listed = ", ".join(x for x in (kept, left, "manifest.json") if x)
        raise type(e)(f"{e}; {target}: {listed}", e.result)
    if sigint:
        raise RunInterrupted(f"interrupted while the results were written; they are complete "
                             f"in {target}", _not_started("", "interrupted"))
    return outcome.results, summary


def plan_tables(target: Path, shapes: Mapping[str, tuple[int, int, int, int]], every: int, *,
                figures: bool, viewer: bool, paper: bool) -> dict[str, tables.TableStorage]:
    """Where each run's table goes (``shapes``: run -> rows, columns, phases and bytes of its
    table): in memory while the invocation's tables fit in the memory limit, the others on
    disk beside the results folder ``target`` (:func:`cosim.tables.plan`); checked first: the
    files the invocation writes (``figures``, ``viewer``, ``paper`` as for
    :func:`cosim.checks.space_needed`) and the tables on disk fit on its file system."""
    storage = tables.plan({name: s[3] for name, s in shapes.items()}, target.parent)
    on_disk = sum(s[3] for name, s in shapes.items() if storage[name].on_disk(s[3]))
    check_space(target, space_needed({name: s[:3] for name, s in shapes.items()}, every,
                                     on_disk, figures=figures, viewer=viewer, paper=paper))
    return storage


def _complete_tables(outcome: _Outcome, folder: Path, every: int, lost_worker: bool) -> None:
    """After the writing: every completed run has its CSV (SIGINT while a run's files were
    written in this process may have stopped it before), and no file half written by a worker
    that died is left."""
    if lost_worker:
        for tmp in folder.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)
    for name, res in outcome.results.items():
        if not (folder / f"{name}.csv").exists():
            write_run(res, folder, every)


def run(planned: PlannedRun, progress: bool = True) -> RunResult:
    """Do one planned run (the tests wrap this to keep the results at full precision)."""
    return planned.run(progress)


def _of_run(by_phase: Mapping[int, Any] | None, phases: int) -> dict[int, Any]:
    """The entries of the phases a run has (0: every phase)."""
    return {k: v for k, v in (by_phase or {}).items() if k <= phases}


def run_all(scenario: Scenario, runs: list[str], out_dir: Path, *,
            output_interval: float | None = None, progress: bool = True, viewer: bool = True,
            plant_fmu: str | Path | None = None,
            controllers: dict[int, str | Path] | None = None,
            phase_parameters: dict[int, dict[str, Any]] | None = None,
            validate: bool = True, coupling: str = DEFAULT_COUPLING,
            command: dict[str, Any] | None = None
            ) -> tuple[dict[str, RunResult], pd.DataFrame]:
    """Plan and check every named run, then run them and publish one folder (see
    :func:`run_and_write`): per run its CSV, ``.columns.json``, figures (``.snapshots.png``,
    ``.tau.png``) and, with ``viewer``, its HTML viewer; for the two reference runs the paper's
    figures and REPORT.md. ``command``: the options as given, recorded in the manifest.
    ``controllers``, ``phase_parameters`` as for :func:`cosim.master.run`, for every run that
    has the phase; a phase that no run has is an error."""
    target = check_folder(out_dir)
    every = rows_every(output_interval, scenario.period)
    unknown = [r for r in runs if r not in scenario.runs]
    if unknown:
        raise KeyError(f"unknown run(s) {unknown}; the scenario has {sorted(scenario.runs)}")
    counts = {r: len(scenario.runs[r]) for r in runs}
    for option, keys in (("--controller", controllers), ("--param", phase_parameters)):
        check_phase_numbers(option, [k for k in keys or {} if k], counts)
    cache = FmuCache(validate)
    try:
        planned = {name: plan(scenario, name, cache, plant_fmu=plant_fmu,
                              controllers=_of_run(controllers, counts[name]),
                              phase_parameters=_of_run(phase_parameters, counts[name]),
                              coupling=coupling) for name in runs}
        storage = plan_tables(target, {name: (*p.table_shape, len(p.plans), p.table_bytes)
                                       for name, p in planned.items()}, every, figures=True,
                              viewer=viewer, paper=set(PAPER_RUNS) <= set(runs))
        for name, p in planned.items():
            p.storage = storage[name]
        inputs = manifest.scenario_inputs(scenario, planned, command or {}, coupling=coupling,
                                          rows_every=every, validate=validate)
        jobs = {name: partial(run, p, progress) for name, p in planned.items()}
        return run_and_write(jobs, target, every, inputs=inputs,
                             run_extras=_scenario_run_extras(scenario, viewer, plant_fmu,
                                                             paper=set(PAPER_RUNS) <= set(runs)),
                             extras=_scenario_extras(scenario, plant_fmu),
                             warm=("cosim.plots", "cosim.viewer") if viewer else ("cosim.plots",))
    finally:
        cache.cleanup()


def _scenario_run_extras(scenario: Scenario, viewer: bool, plant_fmu: str | Path | None,
                         paper: bool) -> list[RunExtras]:
    """Per run: its sidecar and figures (with ``paper``, the paper's figures drawn with them:
    :func:`paper_copies`); with ``viewer``, its HTML viewer (tasks of their own: they take
    about as long)."""
    out: list[RunExtras] = [partial(_run_figures, scenario, plant_fmu, paper)]
    if viewer:
        out.append(partial(_run_viewer, scenario, plant_fmu))
    return out


#: Rows a figure or viewer draws at the most from a table on disk (beyond the memory limit):
#: more are thinned to every n-th row (the phases' first rows and the last kept), so that the
#: drawing's memory stays bounded too; a table in memory is drawn whole.
DRAW_ROWS = 200_000


def drawable(result: RunResult, max_rows: int = DRAW_ROWS) -> RunResult:
    """``result`` to draw: as it is, or, for a table on disk of more than ``max_rows`` rows,
    with every n-th row of it (and each phase's first row and the last row) in memory, its
    phases' rows renumbered."""
    n = len(result.table)
    if not _on_disk(result) or n <= max_rows:
        return result
    table = decimate(result, -(-n // max_rows))
    kept = table.index.to_numpy()
    phases = [replace(p, row_start=int(np.searchsorted(kept, p.row_start)),
                      row_end=int(np.searchsorted(kept, p.row_end))) for p in result.phases]
    meta = {**result.meta, "table_on_disk": False}
    return replace(result, table=table.reset_index(drop=True), phases=phases, meta=meta)


def _run_figures(scenario: Scenario, plant_fmu: str | Path | None, paper: bool,
                 result: RunResult, out_dir: Path) -> None:
    write_run_extras(from_result(scenario, drawable(result), plant_fmu), out_dir,
                     paper_copies(result.name) if paper else None)


def _run_viewer(scenario: Scenario, plant_fmu: str | Path | None, result: RunResult,
                out_dir: Path) -> None:
    from cosim.viewer import viewer_html

    drawn = from_result(scenario, drawable(result), plant_fmu)
    write_text_atomic(viewer_html(drawn), out_dir / f"{drawn.name}.html")


def _scenario_extras(scenario: Scenario, plant_fmu: str | Path | None) -> list[Extras]:
    """With both reference runs: the paper's snapshot figures; its torque and energy figures
    and REPORT.md."""
    return [Extras(partial(_paper_extras, scenario, plant_fmu, part), PAPER_RUNS,
                   (FIG2,) if part == "snapshots" else ()) for part in ("snapshots", "rest")]


#: The runs of the paper's figures and REPORT.md.
PAPER_RUNS = ("individual", "coordinated")
#: The paper's Fig. 2 is the individual run's snapshot figure under the paper's title.
FIG2 = "fig2_individual.png"
FIG2_TITLE = "Individual dual arm operation (cf. Fig. 2)"


def paper_copies(name: str) -> dict[str, str]:
    """The paper's figures that are run ``name``'s snapshot figure under another title (file
    name -> title): drawn once, with the run's figures."""
    return {FIG2: FIG2_TITLE} if name == PAPER_RUNS[0] else {}


def _paper_extras(scenario: Scenario, plant_fmu: str | Path | None, part: str,
                  results: dict[str, RunResult], summary: pd.DataFrame, out_dir: Path) -> None:
    if part == "snapshots":
        shown = {name: drawable(res) for name, res in results.items()}
        drawn = {name: from_result(scenario, res, plant_fmu) for name, res in shown.items()}
        paper_snapshots(drawn, shown, out_dir, fig2=False)  # drawn with the run's figures
    else:
        paper_torque_and_energy({name: drawable(res) for name, res in results.items()},
                                summary, out_dir)
        write_text_atomic(paper_report(results, summary), out_dir / "REPORT.md")


def make_paper_figures(drawn: dict[str, DrawnRun], results: dict[str, RunResult],
                       summary: pd.DataFrame, out_dir: Path, fig2: bool = True) -> list[Path]:
    """Figs. 2 (unless ``fig2`` is false: drawn with the run's figures), 3a, 3b, 4 and the
    energy bars."""
    return [*paper_snapshots(drawn, results, out_dir, fig2),
            *paper_torque_and_energy(results, summary, out_dir)]


def paper_snapshots(drawn: dict[str, DrawnRun], results: dict[str, RunResult],
                    out_dir: Path, fig2: bool = True) -> list[Path]:
    """Figs. 2 (with ``fig2``), 3a and 3b: the snapshots of the individual run and of each
    coordinated phase."""
    from cosim import plots  # matplotlib only where something is drawn

    ind, coo = results["individual"].table, results["coordinated"]
    out = [plots.snapshots(ind, FIG2_TITLE, out_dir / FIG2, drawn["individual"].drawing)
           ] if fig2 else []
    p1, p2 = coo.phases[0], coo.phases[-1]
    df, drawing = coo.table, drawn["coordinated"].drawing
    out.append(plots.snapshots(df.iloc[p1.row_start:p1.row_end + 1],
                               "Coordinated dual arm operation, phase I (cf. Fig. 3a)",
                               out_dir / "fig3a_phase1.png", drawing))
    out.append(plots.snapshots(df.iloc[p2.row_start:p2.row_end + 1],
                               "Coordinated dual arm operation, phase II (cf. Fig. 3b)",
                               out_dir / "fig3b_phase2.png", drawing))
    return out


def paper_torque_and_energy(results: dict[str, RunResult], summary: pd.DataFrame,
                            out_dir: Path) -> list[Path]:
    """Fig. 4 (|tau| of both runs) and the energy bars."""
    from cosim import plots

    ind, coo = results["individual"].table, results["coordinated"]
    return [plots.torque_comparison(ind.iloc[:-1], coo.table.iloc[:-1],
                                    out_dir / "fig4_torque.png",
                                    [p.t_end for p in coo.phases[:-1]]),
            plots.energy_bars(summary, out_dir / "energy.png")]
