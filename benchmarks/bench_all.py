"""Benchmark: where the time of the paper scenario goes, as one table (printed, never asserted).

1. Per part, us per 1 ms step of each reference run: a replay of the dependency-ordered period
   on the built FMUs, the master's calls each timed in CPU time (the timer's own cost
   subtracted; ctypes and the FmuInstance layer included): the plant's doStep; the plant's gets
   (outputs, the controller's inputs, the feedthrough and Boolean outputs) and set of the
   torques; the controller's set of its inputs, get (its evaluation: the control law) and
   doStep. Beside it the controller's step in C (bench_<ctl>_controller, CPU time, no ctypes).
2. The real master (``cosim.master.run``, fmpy's validation off): its step loops' wall time,
   the part in FMI calls, the master's own work per step (what ``cosim run`` prints), and the
   runs' CPU time.
3. Outside the loops, one after the other in one process: imports, the runs (with fmpy's
   validation and the FMUs' loading), the CSVs, each run's figures, each run's HTML viewer, the
   paper's figures, the summary and report (their cost); then as ``cosim run`` does them, in
   worker processes while the next run simulates: the wall time left after the last run.
4. The whole process: ``cosim run`` (both runs, CSVs, figures, viewers, report) and
   ``cosim --help``, wall time.

Wall times on a shared machine vary with its load; the load average is printed, and CPU times
beside the wall times. Run from a checkout's root (any version of the project):
    .venv/bin/python benchmarks/bench_all.py [--skip-process]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path.cwd()
sys.path.insert(0, str(ROOT))

RUNS = ("individual", "coordinated")
PARTS = ("plant doStep", "plant gets/set", "controller set/get/doStep")


class Clock:
    """Wall and CPU time of a block: ``with clock("name"): ...``; totals by name."""

    def __init__(self) -> None:
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}

    def __call__(self, name: str) -> Clock:
        self._name = name
        return self

    def __enter__(self) -> None:
        self._w, self._c = time.perf_counter(), time.process_time()

    def __exit__(self, *exc: object) -> None:
        self.wall[self._name] = self.wall.get(self._name, 0.0) + time.perf_counter() - self._w
        self.cpu[self._name] = self.cpu.get(self._name, 0.0) + time.process_time() - self._c


# ---- 1. per part: a replay of the dependency-ordered period ------------------------------------


def _timer_overhead() -> float:
    """The time one time.thread_time() call adds to an interval it ends (the median)."""
    d = []
    for _ in range(2001):
        a = time.thread_time()
        d.append(time.thread_time() - a)
    return sorted(d)[len(d) // 2]


def replay(scn: Any, run_name: str) -> tuple[dict[str, float], int]:
    """The run's periods made call by call through FmuInstance, each call timed into its part;
    returns the seconds per part and the steps."""
    from cosim import master
    from cosim.fmu import FmuInstance

    tick = _timer_overhead()
    cache = master.FmuCache(validate=False)
    planned = master.plan(scn, run_name, cache)
    plant_f, plans = planned.plant, planned.plans
    plant = FmuInstance(plant_f, "plant")
    rec = master.Recorder(plant, [(p.path.stem, p.diagnostics) for p in plans], 2)
    pout, ptau = plant.real_vector(rec.outputs), plant.real_vector(rec.torques)
    pft, pbool = plant.real_vector(rec.feedthrough), plant.bool_vector(rec.booleans)
    acc = dict.fromkeys(PARTS, 0.0)
    pc, h, steps, t = time.thread_time, scn.period, 0, 0.0
    try:
        plant.initialize(start_time=0.0, parameters=scn.plant_parameters())
        for plan in plans:
            ctrl = FmuInstance(plan.fmu, "controller")
            ctrl.time = t
            params = master.controller_start_parameters(scn, plan, plant.get(pout), rec.index)
            ctrl.initialize(start_time=t, parameters=params)
            cin, pin = ctrl.real_vector(plan.inputs), plant.real_vector(plan.inputs)
            cout = ctrl.real_vector(rec.torques + plan.diagnostics)
            ntau = len(rec.torques)
            for _ in range(plan.steps):
                t0 = pc()
                plant.get(pout)
                x = plant.get(pin)
                t1 = pc()
                ctrl.set(cin, x)
                u = ctrl.get(cout)
                t2 = pc()
                plant.set(ptau, u[:ntau])
                plant.get(pft)
                plant.get_bool(pbool)
                t3 = pc()
                ctrl.step(h)
                t4 = pc()
                plant.step(h)
                t5 = pc()
                acc["plant gets/set"] += (t1 - t0) + (t3 - t2) - 2 * tick
                acc["controller set/get/doStep"] += (t2 - t1) + (t4 - t3) - 2 * tick
                acc["plant doStep"] += t5 - t4 - tick
                t = plant.time
                steps += 1
            ctrl.close()
            for ev in plan.phase.events_at_end:
                plant.set_boolean("grasp", ev == "grasp")
    finally:
        plant.close()
        cache.cleanup()
    return acc, steps


def _child_cpu(cmd: list[str]) -> tuple[str, float]:
    """The first word of the command's output and its CPU time (user + system), s."""
    before = os.times()
    line = subprocess.run(cmd, check=True, text=True, capture_output=True).stdout.split()
    after = os.times()
    return line[0], (after.children_user - before.children_user
                     + after.children_system - before.children_system)


def controller_in_c() -> dict[str, float]:
    """bench_<ctl>_controller (7 repetitions of N steps): us of CPU per step, from the CPU time
    of 2000 steps less that of 200 (instantiation and loading cancel)."""
    from cosim.paths import build_dir

    out: dict[str, float] = {}
    for ctl, phase in (("rac", "1"), ("torque_optimal", "1"), ("torque_optimal", "2")):
        exe = build_dir() / "bin" / f"bench_{ctl}_controller"
        res = build_dir() / "test_resources" / f"{ctl}_controller"
        if not exe.is_file():
            continue
        name, long = _child_cpu([str(exe), f"{res}/", "2000", phase])
        _, short = _child_cpu([str(exe), f"{res}/", "200", phase])
        out[name] = (long - short) / (7 * 1800) * 1e6
    return out


# ---- 2. the real master -------------------------------------------------------------------------


def real_master(scn: Any) -> dict[str, Any]:
    from cosim import master

    out = {}
    for name in RUNS:
        cpu = time.process_time()
        r = master.run(scn, name, progress=False, validate=False)
        loop = getattr(r, "loop_time", 0.0) or sum(p.wall_time for p in r.phases)
        out[name] = {"wall": r.wall_time, "loop": loop, "fmu": r.fmu_time, "steps": r.steps,
                     "exact_loop": hasattr(r, "loop_time"), "cpu": time.process_time() - cpu}
    return out


# ---- 3. outside the loops, stage by stage -------------------------------------------------------


def stages(out_dir: Path) -> Clock:
    """What ``cosim run`` does, stage by stage (the imports first, in a fresh interpreter)."""
    code = ("import time; t = time.perf_counter(); c = time.process_time(); import cosim.jobs; "
            "print(time.perf_counter() - t, time.process_time() - c)")
    wall, cpu = subprocess.run([sys.executable, "-c", code], check=True, text=True,
                               capture_output=True, cwd=ROOT,
                               env={**os.environ, "PYTHONPATH": str(ROOT)}).stdout.split()
    clock = Clock()
    clock.wall["imports"], clock.cpu["imports"] = float(wall), float(cpu)
    import pandas as pd

    from cosim import columns, jobs, master, plots, scenario
    from cosim.report import paper_report
    from cosim.scene import from_result
    from cosim.summary import summarize, to_markdown
    from cosim.viewer import viewer_html

    scn = scenario.load(ROOT / "scenarios" / "paper_scenario.toml")
    results = {}
    for name in RUNS:
        with clock("runs (validation, loading included)"):
            results[name] = master.run(scn, name, progress=False)
    every = jobs.rows_every(0.01, scn.period)
    with clock("CSVs"):
        for r in results.values():
            jobs.write_run(r, out_dir, every)
    with clock("summary, report"):
        summary = pd.concat([summarize(r) for r in results.values()], ignore_index=True)
        jobs.write_text_atomic(to_markdown(summary), out_dir / "summary.md")
    drawn = {n: from_result(scn, r, None) for n, r in results.items()}
    for d in drawn.values():
        with clock("run figures"):
            jobs.write_text_atomic(columns.to_json(d.info), out_dir / f"{d.name}.columns.json")
            plots.run_figures(d, out_dir, jobs.paper_copies(d.name))
        with clock("viewers"):
            jobs.write_text_atomic(viewer_html(d), out_dir / f"{d.name}.html")
    with clock("paper figures"):
        jobs.make_paper_figures(drawn, results, summary, out_dir, fig2=False)  # drawn above
    with clock("summary, report"):
        jobs.write_text_atomic(paper_report(results, summary), out_dir / "REPORT.md")
    return clock


def writing_tail(out_dir: Path) -> dict[str, float]:
    """``cosim run``'s writing as it is done (jobs.run_all in this process, its workers
    writing while the next run simulates): the wall time from the end of the last run to the
    published folder, and the whole call."""
    from cosim import jobs, scenario

    scn = scenario.load(ROOT / "scenarios" / "paper_scenario.toml")
    marks: dict[str, float] = {}
    do_runs = jobs._do_runs

    def timed(*args: Any, **kwargs: Any) -> Any:
        out = do_runs(*args, **kwargs)
        marks["runs done"] = time.perf_counter()
        return out

    jobs._do_runs = timed
    try:
        t = time.perf_counter()
        jobs.run_all(scn, list(RUNS), out_dir / "tail", progress=False)
        end = time.perf_counter()
    finally:
        jobs._do_runs = do_runs
    return {"after the last run: CSVs, figures, viewers, report, publish": end - marks["runs done"],
            "run_all (plan, runs, writing)": end - t}


# ---- 4. the whole process -----------------------------------------------------------------------


def whole_process(args: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """Wall and CPU time of ``python -m cosim ARGS`` in a fresh process."""
    before = os.times()
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cosim", *args], check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL,
                   env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})})
    wall = time.perf_counter() - t
    after = os.times()
    return wall, (after.children_user - before.children_user
                  + after.children_system - before.children_system)


# ---- the table ----------------------------------------------------------------------------------


def _row(label: str, values: list[str], note: str = "") -> None:
    print(f"| {label} | " + " | ".join(values) + (f" | {note} |" if note else " | |"))


def _per_step(seconds: float, steps: int) -> str:
    return f"{seconds / steps * 1e6:.1f}"


def print_loops(parts: dict[str, tuple[dict[str, float], int]], c_ctl: dict[str, float],
                real: dict[str, Any]) -> None:
    """Sections 1 and 2: the parts and the master's loops."""
    print("\n| part, us per 1 ms step | individual | coordinated | |")
    print("|---|---|---|---|")
    for part in PARTS:
        _row(part, [_per_step(parts[n][0][part], parts[n][1]) for n in RUNS],
             "replay, CPU time of each call (ctypes included)")
    if c_ctl:
        ind = c_ctl.get("rac_controller", float("nan"))
        coo = ", ".join(f"{v:.1f}" for k, v in c_ctl.items() if k.startswith("torque"))
        _row("controller step in C", [f"{ind:.1f}", coo], "bench_*_controller, CPU time "
             "(phase I, II; set q, qd, doStep, get tau)")
    _row("FMI calls in the master's loop", [_per_step(real[n]["fmu"], real[n]["steps"])
                                            for n in RUNS], "cosim.master.run")
    _row("master (loop less FMI calls)",
         [_per_step(real[n]["loop"] - real[n]["fmu"], real[n]["steps"]) for n in RUNS],
         "" if all(r["exact_loop"] for r in real.values()) else
         "loop = the phases' wall time; FMI calls included the recorder then")
    _row("step loop, s", [f"{real[n]['loop']:.3f}" for n in RUNS],
         f"both: {sum(r['loop'] for r in real.values()):.3f} s")
    _row("run, s (set-up and loading included)", [f"{real[n]['wall']:.3f}" for n in RUNS])
    _row("run, CPU s", [f"{real[n]['cpu']:.3f}" for n in RUNS],
         f"both: {sum(r['cpu'] for r in real.values()):.3f} s")


def print_stages(clock: Clock) -> None:
    """Section 3."""
    print("\n| outside the loops (one process) | wall s | CPU s |")
    print("|---|---|---|")
    for k in clock.wall:
        print(f"| {k} | {clock.wall[k]:.2f} | {clock.cpu[k]:.2f} |")
    drawn = ("CSVs", "run figures", "paper figures")
    print(f"| CSVs + figures | {sum(clock.wall[k] for k in drawn):.2f} | "
          f"{sum(clock.cpu[k] for k in drawn):.2f} |")


def print_tail(tail: dict[str, float]) -> None:
    print("\n| cosim run's writing, in worker processes (wall) | s |")
    print("|---|---|")
    for k, v in tail.items():
        print(f"| {k} | {v:.2f} |")


def print_process(tmp: Path) -> None:
    """Section 4."""
    runs: list[tuple[str, list[str], dict[str, str] | None]] = [
        ("cosim run (both runs, CSVs, figures, viewers, report)",
         ["run", "--out", str(tmp / "run"), "--no-progress"], None),
        ("cosim run --no-viewer", ["run", "--out", str(tmp / "run2"), "--no-progress",
                                   "--no-viewer"], None),
        ("cosim run --no-viewer, validation not cached",
         ["run", "--out", str(tmp / "run3"), "--no-progress", "--no-viewer"],
         {"COSIM_CACHE_DIR": str(tmp / "cold")}),
        ("cosim --help", ["--help"], None)]
    print("\n| whole process | wall s | CPU s |")
    print("|---|---|---|")
    for label, argv, env in runs:
        wall, cpu = whole_process(argv, env)
        print(f"| {label} | {wall:.2f} | {cpu:.2f} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-process", action="store_true",
                    help="leave out the whole-process cosim run (section 4)")
    args = ap.parse_args()
    from cosim import scenario

    scn = scenario.load(ROOT / "scenarios" / "paper_scenario.toml")
    print(f"{ROOT}: load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    parts = {name: replay(scn, name) for name in RUNS}
    print_loops(parts, controller_in_c(), real_master(scn))
    with tempfile.TemporaryDirectory() as tmp:
        print_stages(stages(Path(tmp)))
        print_tail(writing_tail(Path(tmp)))
        if not args.skip_process:
            print_process(Path(tmp))
    return 0


if __name__ == "__main__":
    sys.exit(main())
