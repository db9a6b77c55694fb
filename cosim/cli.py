"""Command-line interface: ``cosim --help``."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.couplings import COUPLINGS, DEFAULT_COUPLING
from cosim.paths import RESULTS, SCENARIOS, fmu_dir, fmu_path

# Only what the parser needs is imported here (`cosim --help` loads neither numpy nor fmpy);
# each command imports its own modules.
if TYPE_CHECKING:
    from cosim.master import RunResult
    from cosim.scenario import Scenario

DEFAULT_SCENARIO = SCENARIOS / "paper_scenario.toml"


def _phase_keyed(items: list[str], sep: str, what: str) -> dict[int, list[str]]:
    """'2=x' / '2:x' -> {2: ['x']}; a bare 'x' applies to every phase (key 0)."""
    out: dict[int, list[str]] = {}
    for it in items:
        head, _, tail = it.partition(sep)
        if tail and head.isdigit():
            if int(head) == 0:
                raise ValueError(f"{what} {it!r}: phase numbers start at 1")
            out.setdefault(int(head), []).append(tail)
        else:
            out.setdefault(0, []).append(it)
    return out


def _parse_params(items: list[str]) -> dict[int, dict[str, Any]]:
    from cosim.scenario import toml_value

    out: dict[int, dict[str, Any]] = {}
    for phase, specs in _phase_keyed(items, ":", "--param").items():
        for s in specs:
            if "=" not in s:
                raise ValueError(f"--param {s!r} must look like [PHASE:]NAME=VALUE")
            name, value = s.split("=", 1)
            out.setdefault(phase, {})[name.strip()] = toml_value(value)
    return out


def _add_scenario_options(p: argparse.ArgumentParser) -> None:
    """The options that choose a scenario and its FMUs (``run`` and ``export-ssp``)."""
    p.add_argument("--scenario", default=str(DEFAULT_SCENARIO),
                   help="scenario TOML (default: scenarios/paper_scenario.toml)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scenario value, TOML syntax (e.g. control.kp=50)")
    p.add_argument("--controller", action="append", default=[], metavar="[PHASE=]FMU",
                   help="swap in a controller FMU (path or built identifier) for every phase "
                   "or for phase PHASE (1-based)")
    p.add_argument("--param", action="append", default=[], metavar="[PHASE:]NAME=VALUE",
                   help="set a controller FMU parameter (e.g. 1:nullspace_damping=2.0)")
    p.add_argument("--plant", help="plant FMU (default: the built one)")
    p.add_argument("--saturate", action="store_true",
                   help="the plant clips each torque to +-its joint's URDF effort limit before "
                   "it acts (the scenario key control.saturate = true)")
    p.add_argument("--no-validate", action="store_true",
                   help="skip fmpy's validation of the FMUs (for an FMU it rejects for cosmetic "
                   "reasons); a warning is printed, the connection checks still apply")


def _scenario_options(args: argparse.Namespace) -> tuple[Scenario, dict[str, Any]]:
    """The scenario of the options and the master's keyword arguments for its FMUs."""
    from cosim.scenario import load

    scn = load(args.scenario, [*args.set, *(["control.saturate=true"] if args.saturate else [])])
    controllers = {k: v[-1] for k, v in _phase_keyed(args.controller, "=", "--controller").items()}
    for spec in controllers.values():
        if spec.endswith(".fmu") and not Path(spec).exists():
            raise FileNotFoundError(f"controller FMU not found: {spec}")
    return scn, {"controllers": controllers, "phase_parameters": _parse_params(args.param),
                 "plant_fmu": args.plant, "validate": _validate(args)}


def _validate(args: argparse.Namespace) -> bool:
    """Whether fmpy validates the FMUs (--no-validate warns that it does not)."""
    if args.no_validate:
        print("cosim: warning: --no-validate: the FMUs are not checked by fmpy's validator",
              file=sys.stderr)
    return not args.no_validate


def _print_results(results: dict[str, RunResult], out: Path) -> None:
    for name, res in results.items():
        coupling = res.meta.get("coupling", "-")
        print(f"{name} ({coupling}): {res.steps} steps, wall {res.wall_time:.2f} s; step loop "
              f"{res.loop_time:.2f} s = FMI calls {res.fmu_time:.2f} s + master "
              f"{res.overhead_per_step * 1e6:.1f} us/step -> {out / (name + '.csv')}")
    print(f"summary: {out / 'summary.csv'}")


def _command(args: argparse.Namespace) -> dict[str, Any]:
    """The options as given, for the manifest."""
    return {"argv": sys.argv[1:] if args.argv is None else args.argv, "set": args.set,
            "param": args.param, "controller": args.controller, "plant": args.plant,
            "saturate": args.saturate, "run": args.run, "output_interval": args.output_interval}


def _cmd_run(args: argparse.Namespace) -> int:
    from cosim.results import check_folder

    out = check_folder(args.out)  # first: a folder that cannot be written stops everything
    if args.ssp:
        return _cmd_run_ssp(args, out)
    if args.step is not None:
        raise ValueError("--step applies to a run from an SSP; a scenario's step is "
                         "--set control.period=...")
    from cosim.jobs import run_all

    scn, run_kwargs = _scenario_options(args)
    runs = args.run or ["individual", "coordinated"]
    results, _ = run_all(scn, runs, out, output_interval=args.output_interval,
                         progress=not args.no_progress, coupling=args.coupling,
                         viewer=not args.no_viewer, command=_command(args), **run_kwargs)
    _print_results(results, out)
    return 0


def _add_ssp_run_options(r: argparse.ArgumentParser) -> None:
    r.add_argument("ssp", nargs="?", metavar="FILE.ssp",
                   help="run the system of an SSP archive instead of a scenario (connections "
                   "and parameters from its SSD; see export-ssp)")
    r.add_argument("--step", type=float,
                   help="with FILE.ssp: the master's step, s (default: the SSD's annotation)")


def _cmd_run_ssp(args: argparse.Namespace, out: Path) -> int:
    from cosim.jobs import plan_tables, rows_every, run_and_write
    from cosim.manifest import ssp_inputs
    from cosim.ssp_run import SspRun

    scenario_only = {"--scenario": args.scenario != str(DEFAULT_SCENARIO), "--set": args.set,
                     "--controller": args.controller, "--param": args.param,
                     "--plant": args.plant, "--saturate": args.saturate, "--run": args.run}
    given = [k for k, v in scenario_only.items() if v]
    if given:
        raise ValueError(f"{', '.join(given)}: scenario options do not apply to a run from an "
                         "SSP (its SSD gives the FMUs, connections and parameters)")
    validate = _validate(args)
    with SspRun(args.ssp, step=args.step, validate=validate) as system:
        every = rows_every(args.output_interval, system.period)
        storage = plan_tables(out, {system.name: (*system.table_shape, 1, system.table_bytes)},
                              every, figures=False, viewer=False, paper=False)[system.name]
        inputs = ssp_inputs(Path(args.ssp), _command(args), period=system.period,
                            rows_every=every, validate=validate)
        results, _ = run_and_write(
            {system.name: lambda: system.run(not args.no_progress, storage)}, out, every,
            inputs=inputs)
    _print_results(results, out)
    return 0


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from cosim.ssp import export_ssp

    scn, run_kwargs = _scenario_options(args)
    exp = export_ssp(scn, args.run, args.out, phase=args.phase, **run_kwargs)
    s = exp.system
    print(f"{exp.path}: system '{s.name}', {s.start_time:g} s to {s.stop_time:g} s, step "
          f"{s.step_size:g} s, {len(s.connections)} connections, {len(exp.plant)} plant and "
          f"{len(exp.controller)} controller parameters")
    for note in exp.notes:
        print(f"  note: {note}")
    return 0


def _add_export_ssp_parser(sub: Any) -> None:
    e = sub.add_parser("export-ssp", help="write a phase of a run as an SSP 1.0 archive (plant "
                       "and controller FMUs, connections, parameters, default experiment)")
    e.add_argument("run", help="the scenario's run (e.g. individual)")
    e.add_argument("--phase", type=int, default=1,
                   help="phase to export, 1-based (default 1); for N > 1 the scenario is run "
                   "up to the end of phase N - 1, whose state the plant starts from")
    e.add_argument("--out", required=True, metavar="FILE.ssp", help="SSP archive to write")
    _add_scenario_options(e)
    e.set_defaults(func=_cmd_export_ssp)


def _cmd_list(args: argparse.Namespace) -> int:
    from cosim.scenario import load

    scn = load(args.scenario)
    print(f"scenario {scn.path}\n  robot {scn.robot}\n  period {scn.period} s")
    for name, phases in scn.runs.items():
        print(f"run '{name}':")
        for i, p in enumerate(phases, 1):
            extra = f", until {p.until}" if p.until else ""
            ev = f", then {'+'.join(p.events_at_end)}" if p.events_at_end else ""
            print(f"  {i}. {p.name}: {p.controller} for {p.duration:g} s{extra}{ev}"
                  f"{' ' + str(p.parameters) if p.parameters else ''}")
    print(f"built FMUs in {fmu_dir()}:")
    for f in sorted(fmu_dir().glob("*.fmu")):
        print(f"  {f.name}")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from cosim import columns
    from cosim.plots import plot_columns

    first = Path(args.csv[0])
    out = Path(args.out) if args.out else first.with_name(
        f"{first.name.removesuffix('.csv')}.plot.png")
    infos = [columns.load(c) for c in args.csv]
    plot_columns(args.csv, args.y, out, x=args.x, deg=args.deg, log=args.log, infos=infos)
    print(f"wrote {out.resolve()}")
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from cosim.animate import Options, animate
    from cosim.scene import load_run

    csv = Path(args.csv)
    out = Path(args.out) if args.out else csv.with_name(f"{csv.name.removesuffix('.csv')}.gif")
    run = load_run(csv, args.scenario)
    opts = Options(view=args.view, fps=args.fps, speed=args.speed, dpi=args.dpi,
                   progress=not args.no_progress)
    animate(run, out, opts)
    print(f"wrote {out.resolve()} ({out.stat().st_size / 1e6:.2f} MB)")
    return 0


def _add_animate(sub: argparse._SubParsersAction) -> None:
    a = sub.add_parser("animate", help="animate a result CSV: GIF, MP4 (needs ffmpeg) or an "
                       "interactive HTML viewer")
    a.add_argument("csv", help="result CSV (its .columns.json and .phases.csv are read if "
                   "present)")
    a.add_argument("--out", help="FILE.gif, FILE.mp4 or FILE.html (default: the CSV's name "
                   "with .gif)")
    a.add_argument("--view", choices=["3d", "top", "side"], default="3d",
                   help="3-D, top (x-y) or side (x-z) view (GIF and MP4; default 3d)")
    a.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per second of animation (default 1)")
    a.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    a.add_argument("--dpi", type=int, default=80,
                   help="pixels per inch of the 7.2 x 4.2 in frame (default 80)")
    a.add_argument("--scenario", help="draw with this scenario's robot and target (default: "
                   "the run's, from its .columns.json; else the paper scenario)")
    a.add_argument("--no-progress", action="store_true", help="no progress bar")
    a.set_defaults(func=_cmd_animate)


def _cmd_demo_plant(args: argparse.Namespace) -> int:
    from cosim.plant_demo import main_demo

    out = main_demo(Path(args.fmu) if args.fmu else fmu_path("plant"), Path(args.out),
                    args.duration, args.torque)
    print(f"wrote {out}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    fmus = args.fmus or sorted(fmu_dir().glob("*.fmu"))
    if not fmus:
        raise FileNotFoundError(f"no FMUs given and none in {fmu_dir()}")
    bad = 0
    for f in fmus:
        problems = validate_fmu(str(f))
        print(f"{f}: {'OK' if not problems else f'{len(problems)} problem(s)'}")
        for p in problems:
            print(f"  - {p}")
        bad += bool(problems)
    return 1 if bad else 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    if args.plot:
        return _sweep_plot(args)
    if not args.file:
        raise ValueError("cosim sweep needs a sweep FILE (or --plot DIR)")
    from cosim.sweep import SweepInterrupted, run_sweep
    from cosim.sweep_spec import load as load_sweep

    spec = load_sweep(args.file, args.set)
    out = Path(args.out) if args.out else spec.out or Path("sweeps") / spec.name
    t0 = time.perf_counter()
    try:
        table = run_sweep(spec, out=out, scheduler=args.scheduler, workers=args.workers,
                          keep_series=args.keep_series, retry_failed=args.retry_failed,
                          fresh=args.fresh, plant_fmu=args.plant,
                          progress=not args.no_progress)
    except SweepInterrupted as e:
        print(f"cosim sweep: interrupted; {len(e.table)} finished case(s) kept in "
              f"{out / 'cases.parquet'}; run the same command again to resume",
              file=sys.stderr)
        return 130
    counts = table["status"].value_counts().to_dict()
    warned = int((table["warnings"].fillna(0) > 0).sum()) if "warnings" in table else 0
    note = (f"; {warned} of them logged warnings (columns warnings, first_warning)"
            if warned else "")
    print(f"{spec.name}: {len(table)} cases ({', '.join(f'{n} {s}' for s, n in counts.items())})"
          f" in {time.perf_counter() - t0:.1f} s -> {out / 'cases.parquet'}{note}")
    return 0


def _sweep_plot(args: argparse.Namespace) -> int:
    import pandas as pd

    from cosim.sweep_report import plot_map

    if not (args.x and args.z):
        raise ValueError("--plot needs --x KEY and --z METRIC (and --y KEY for a map)")
    directory = Path(args.plot)
    table_file = directory / "cases.parquet"
    if not table_file.exists():
        raise FileNotFoundError(f"{table_file} does not exist (run the sweep first)")
    out = Path(args.out) if args.out else directory / f"{args.z}.png"
    plot_map(pd.read_parquet(table_file), args.x, args.z, out, y=args.y, study=args.study,
             mark=[float(v) for v in args.mark.split(",")] if args.mark else ())
    print(f"wrote {out}")
    return 0


def _add_sweep_parser(sub: Any) -> None:
    sw = sub.add_parser("sweep", help="run a parameter sweep on Dask (resumable), or plot one",
                        description="Run every case of a sweep FILE (TOML) on a Dask cluster; "
                        "rows go to OUT/cases.parquet and cases.csv as cases finish, and a "
                        "rerun skips the cases already done. --plot DIR draws a map instead.")
    sw.add_argument("file", nargs="?", help="sweep file (e.g. scenarios/claim_map.toml)")
    sw.add_argument("--scheduler", metavar="ADDRESS",
                    help="an existing Dask scheduler (default: a LocalCluster on 127.0.0.1)")
    sw.add_argument("--workers", type=int, metavar="N",
                    help="LocalCluster worker processes (default: one per core); with "
                    "--scheduler, wait for N workers")
    sw.add_argument("--out", metavar="DIR", help="results folder (default: the file's "
                    "sweep.out, else sweeps/NAME; with --plot: the PNG to write)")
    sw.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a scenario value in every case (TOML syntax)")
    sw.add_argument("--keep-series", action="store_true",
                    help="keep each case's time series (OUT/series/KEY.RUN.parquet)")
    sw.add_argument("--retry-failed", action="store_true", help="rerun failed cases too")
    sw.add_argument("--fresh", action="store_true", help="rerun every case")
    sw.add_argument("--plant", help="plant FMU (default: the built one)")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.add_argument("--plot", metavar="DIR", help="plot a sweep's results folder")
    sw.add_argument("--x", help="--plot: the axis along x")
    sw.add_argument("--y", help="--plot: the axis along y (none: a line plot)")
    sw.add_argument("--z", metavar="METRIC", help="--plot: the metric to colour by")
    sw.add_argument("--study", help="--plot: only this study's cases")
    sw.add_argument("--mark", metavar="X[,Y]", help="--plot: a point to mark")
    sw.set_defaults(func=_cmd_sweep)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cosim",
        description="Co-simulation of the free-flying dual-arm space robot FMUs "
        "(Yoshida, Kurazume & Umetani, ICRA 1991).",
    )
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run a scenario's runs (or an SSP's system) and write "
                       "results (CSV, summary, figures, report)")
    _add_scenario_options(r)
    r.add_argument("--run", action="append", default=[],
                   help="run to do (repeatable; default: individual and coordinated)")
    r.add_argument("--coupling", choices=COUPLINGS, default=DEFAULT_COUPLING,
                   help="how plant and controller exchange values at each period: "
                   "dependency-ordered (default: plant outputs -> controller -> tau at t, then "
                   "both FMUs step), jacobi (both step from t, outputs exchanged after the step: "
                   "the plant gets tau one period late), gauss-seidel (plant steps first, the "
                   "controller then steps with its new outputs); see cosim/master.py")
    r.add_argument("--out", default=str(RESULTS), help="results folder (default: results/)")
    r.add_argument("--output-interval", type=float, default=None,
                   help="time between CSV rows, s: a multiple of the period (default 0.01 "
                   "rounded to a whole number of periods; summaries use every step)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_ssp_run_options(r)
    r.add_argument("--no-viewer", action="store_true",
                   help="no interactive HTML viewer per run (<run>.html, about 5-7 MB)")
    r.set_defaults(func=_cmd_run)
    _add_export_ssp_parser(sub)

    ls = sub.add_parser("list", help="list a scenario's runs and the built FMUs")
    ls.add_argument("--scenario", default=str(DEFAULT_SCENARIO))
    ls.set_defaults(func=_cmd_list)

    pl = sub.add_parser("plot", help="plot columns of result CSVs (joint names and units from "
                        "their .columns.json)")
    pl.add_argument("csv", nargs="+", help="result CSV files")
    pl.add_argument("--y", action="append", default=[], required=True,
                    help="column to plot (repeatable); 'tau_norm' for |tau|")
    pl.add_argument("--x", default="time", help="column on the x axis (default: time)")
    pl.add_argument("--deg", action="store_true",
                    help="angles and angular rates in degrees (columns in rad, rad/s)")
    pl.add_argument("--log", action="store_true", help="logarithmic y axis (absolute values)")
    pl.add_argument("--out", help="PNG to write (default: <first csv>.plot.png beside it; the "
                    "path written is printed)")
    pl.set_defaults(func=_cmd_plot)

    _add_animate(sub)

    v = sub.add_parser("validate", help="validate FMUs with fmpy (default: all built ones)")
    v.add_argument("fmus", nargs="*", type=Path)
    v.set_defaults(func=_cmd_validate)

    d = sub.add_parser("demo-plant", help="run the plant FMU open loop under constant torques")
    d.add_argument("--fmu", help="plant FMU (default: the built one)")
    d.add_argument("--duration", type=float, default=3.0, help="simulated time, s (default 3)")
    d.add_argument("--torque", type=float, default=0.05,
                   help="torque magnitude on every joint, N m (default 0.05)")
    d.add_argument("--out", default=str(RESULTS / "plant_constant_torque.csv"),
                   help="CSV to write (default results/plant_constant_torque.csv)")
    d.set_defaults(func=_cmd_demo_plant)
    _add_sweep_parser(sub)
    debug = "show the traceback of an error instead of its one-line message"
    p.add_argument("--debug", action="store_true", help=debug)
    for command in sub.choices.values():
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help=debug)
    return p


def _one_line(e: BaseException) -> str:
    text = e.args[0] if isinstance(e, KeyError) and e.args else e
    return " ".join(str(text).split()) or type(e).__name__


def _failure(e: BaseException) -> tuple[int, str]:
    """The exit code and the message of an error: 2 for input refused before anything ran, 1
    for a run that failed (or anything else), 130 for SIGINT."""
    from cosim.fmu import FmuError
    from cosim.master import RunError, RunInterrupted
    from cosim.results import ResultsFolderError

    if isinstance(e, RunInterrupted):
        return 130, _one_line(e)
    if isinstance(e, KeyboardInterrupt):
        return 130, "interrupted (SIGINT); nothing was written"
    if isinstance(e, RunError):
        return 1, _one_line(e)
    if isinstance(e, FileNotFoundError | ValueError | KeyError | FmuError | ResultsFolderError):
        return 2, _one_line(e)
    if isinstance(e, OSError | MemoryError):
        return 1, f"{type(e).__name__}: {_one_line(e)}"
    return 1, f"{type(e).__name__}: {_one_line(e)} (an internal error; --debug shows where)"


def main(argv: list[str] | None = None) -> int:
    """Run the command; every error is one line ``cosim: error: ...`` on stderr (with
    ``--debug`` the traceback instead)."""
    args = build_parser().parse_args(argv)
    args.argv = None if argv is None else list(argv)
    # numpy's OpenBLAS starts a thread per core that spins after each call; the master's
    # arrays are small, and the cores belong to the FMUs and the writing workers
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        return int(args.func(args))
    except (Exception, KeyboardInterrupt) as e:
        if args.debug:
            raise
        code, message = _failure(e)
        print(f"cosim: error: {message}", file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
