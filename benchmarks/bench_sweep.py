"""Sweep throughput on a LocalCluster (printed, never asserted):

1. cases per second with 1 and 2 workers on reference-length cases (both runs, 30 s of
   simulated time a case), and the speed-up (target >= 1.7x on 2 cores);
2. the per-case overhead outside the FMUs, as a share of a case's wall time on its worker
   (target < 10 %): the sweep's own (summaries and metrics, and loading the FMUs in a worker's
   first case: the case's wall time less the master's runs) and the master's loop (its runs
   less the FMU calls); and end to end, the share of the workers' time not in FMU calls (adds
   scheduling, transfer, rows); and the FMU loads per worker (``fmu_loads``: one per FMU file
   with the worker's cache, not one per case), with the sweep's own overhead of the cases
   that loaded FMUs (cold) and of those that did not (warm), and a warm case's share of its
   wall time outside the FMUs (the first case of each worker also loads them once);
3. the peak memory (RSS) of the client and of each worker over a 1000-case short sweep,
   sampled as the cases finish (target: flat in the number of cases).

    .venv/bin/python benchmarks/bench_sweep.py [--cases 8] [--many 1000]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

import psutil
import pyarrow.parquet as pq

from cosim.paths import SCENARIOS
from cosim.sweep import run_sweep

SWEEP = """
[sweep]
name = "bench"
scenario = "{scenario}"
set = {set}
metrics = ["E_abs_ratio", "*.all.E_abs_J"]
[[study]]
name = "kp"
grid."control.kp" = {{ start = 80.0, stop = 120.0, num = {n} }}
"""


def _sweep_file(folder: Path, n: int, overrides: list[str]) -> Path:
    path = folder / f"bench_{n}.toml"
    path.write_text(SWEEP.format(scenario=SCENARIOS / "paper_scenario.toml", n=n,
                                 set=str(overrides).replace("'", '"')))
    return path


def throughput(folder: Path, n: int, workers: int) -> dict[str, float]:
    path = _sweep_file(folder, n, [])
    t0 = time.perf_counter()
    table = run_sweep(path, out=folder / f"out_{workers}", workers=workers, progress=False,
                      outputs=False)
    wall = time.perf_counter() - t0
    case_wall = float(table["wall_time_s"].sum())
    run_wall = float(table["run_wall_s"].sum())
    fmu = float(table["fmu_time_s"].sum())
    own = table["wall_time_s"] - table["run_wall_s"]  # a case's time outside the master's runs
    cold = table["fmu_loads"] > 0
    outside = 1 - table["fmu_time_s"] / table["wall_time_s"]  # a case's share outside the FMUs
    return {"wall": wall, "rate": n / wall, "case_wall": case_wall / n,
            "sweep_overhead": (case_wall - run_wall) / case_wall,
            "master_overhead": (run_wall - fmu) / case_wall,
            "end_to_end_overhead": (wall * workers - fmu) / (wall * workers),
            "loads": table.groupby("worker")["fmu_loads"].sum().astype(int).tolist(),
            "cases": table.groupby("worker").size().tolist(),
            "cold_own": float(own[cold].mean()) if cold.any() else float("nan"),
            "warm_outside": float(outside[~cold].mean()) if (~cold).any() else float("nan"),
            "warm_own": float(own[~cold].mean()) if (~cold).any() else float("nan")}


class _Sampler(threading.Thread):
    """RSS of this process and of its child processes (the LocalCluster's workers), with the
    number of rows written so far."""

    def __init__(self, parts: Path) -> None:
        super().__init__(daemon=True)
        self.parts = parts
        self.samples: list[tuple[int, float, float]] = []  # rows done, client MB, worker MB
        self.stop = threading.Event()

    def _rows(self) -> int:
        n = 0
        for f in self.parts.glob("part-*.parquet"):
            try:
                n += pq.read_metadata(f).num_rows
            except OSError:
                pass
        return n

    def run(self) -> None:
        me = psutil.Process()
        while not self.stop.is_set():
            workers = [c.memory_info().rss for c in me.children(recursive=True)
                       if c.is_running()]
            self.samples.append((self._rows(), me.memory_info().rss / 2**20,
                                 max(workers, default=0) / 2**20))
            self.stop.wait(0.5)


def memory(folder: Path, n: int) -> list[tuple[int, float, float]]:
    short = ["path.individual_duration=0.02", "path.phase1_duration=0.02",
             "path.phase2_duration=0.02"]
    path = _sweep_file(folder, n, short)
    out = folder / "out_many"
    sampler = _Sampler(out / "parts")
    sampler.start()
    try:
        run_sweep(path, out=out, workers=2, progress=False, outputs=False)
    finally:
        sampler.stop.set()
        sampler.join()
    return sampler.samples


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=8, help="reference-length cases (default 8)")
    ap.add_argument("--many", type=int, default=1000, help="short cases for the memory run")
    args = ap.parse_args()
    print("load average at the start: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        folder = Path(tmp)
        res = {w: throughput(folder, args.cases, w) for w in (1, 2)}
        for w, r in res.items():
            print(f"{w} worker(s): {args.cases} reference cases in {r['wall']:.1f} s = "
                  f"{r['rate']:.3f} cases/s; a case {r['case_wall']:.2f} s on its worker, of "
                  f"it outside the FMUs: sweep {r['sweep_overhead'] * 100:.1f} %, master loop "
                  f"{r['master_overhead'] * 100:.1f} %; end to end "
                  f"{r['end_to_end_overhead'] * 100:.1f} % of the workers' time")
            print(f"  FMU loads per worker {r['loads']} for cases per worker {r['cases']}; "
                  f"a case's own time outside the runs: {r['cold_own'] * 1e3:.1f} ms cold "
                  f"(loading the FMUs), {r['warm_own'] * 1e3:.1f} ms warm; a warm case outside the "
                  f"FMUs: {r['warm_outside'] * 100:.1f} % of its wall time (target < 10 %)")
        print(f"speed-up 2 vs 1 worker: {res[2]['rate'] / res[1]['rate']:.2f}x (target >= 1.7)")
        samples = memory(folder, args.many)
        print(f"{args.many} short cases on 2 workers; peak RSS (MB) by cases done:")
        for frac in (0.1, 0.25, 0.5, 0.75, 1.0):
            upto = [s for s in samples if s[0] <= frac * args.many]
            if upto:
                print(f"  <= {int(frac * args.many):5d} cases: client "
                      f"{max(s[1] for s in upto):7.1f}, largest worker "
                      f"{max(s[2] for s in upto):7.1f}")
    print("load average at the end: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
