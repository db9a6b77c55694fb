"""Benchmark: wall time of the two reference runs (individual + coordinated) of the paper
scenario, split into time inside the FMUs and master overhead per step.

Prints figures only. Run: .venv/bin/python benchmarks/bench_master.py [--repeat N]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim import master, scenario  # noqa: E402
from cosim.paths import SCENARIOS  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3, help="repetitions (best is reported)")
    args = ap.parse_args()
    scn = scenario.load(SCENARIOS / "paper_scenario.toml")
    best: dict[str, tuple[float, float, int]] = {}
    for _ in range(args.repeat):
        for name in ("individual", "coordinated"):
            r = master.run(scn, name, progress=False)
            if name not in best or r.wall_time < best[name][0]:
                best[name] = (r.wall_time, r.fmu_time, r.steps)
    total_wall = sum(v[0] for v in best.values())
    total_fmu = sum(v[1] for v in best.values())
    total_steps = sum(v[2] for v in best.values())
    for name, (wall, fmu, steps) in best.items():
        print(f"{name:12s} {steps:6d} steps  wall {wall:6.3f} s  in FMUs {fmu:6.3f} s  "
              f"master {(wall - fmu) / steps * 1e6:5.1f} us/step  "
              f"({(wall - fmu) / wall * 100:4.1f} % of the run)")
    print(f"{'both':12s} {total_steps:6d} steps  wall {total_wall:6.3f} s  in FMUs "
          f"{total_fmu:6.3f} s  master {(total_wall - total_fmu) / total_steps * 1e6:5.1f} "
          f"us/step ({(total_wall - total_fmu) / total_wall * 100:4.1f} % of the total); "
          f"target: under 3 s, master under a third")
    return 0


if __name__ == "__main__":
    sys.exit(main())
