"""Command-line interface: ``cosim --help``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.paths import RESULTS, fmu_path


def _cmd_demo_plant(args: argparse.Namespace) -> int:
    from cosim.plant_demo import main_demo

    out = main_demo(Path(args.fmu) if args.fmu else fmu_path("plant"), Path(args.out),
                    args.duration, args.torque)
    print(f"wrote {out}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    bad = 0
    for f in args.fmus:
        problems = validate_fmu(str(f))
        print(f"{f}: {'OK' if not problems else f'{len(problems)} problem(s)'}")
        for p in problems:
            print(f"  - {p}")
        bad += bool(problems)
    return 1 if bad else 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cosim",
        description="Co-simulation of the free-flying dual-arm space robot FMUs "
        "(Yoshida, Kurazume & Umetani, ICRA 1991).",
    )
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo-plant", help="run the plant FMU open loop under constant torques")
    d.add_argument("--fmu", help="plant FMU (default: the built one)")
    d.add_argument("--duration", type=float, default=3.0, help="simulated time, s (default 3)")
    d.add_argument("--torque", type=float, default=0.05,
                   help="torque magnitude on every joint, N m (default 0.05)")
    d.add_argument("--out", default=str(RESULTS / "plant_constant_torque.csv"),
                   help="CSV to write (default results/plant_constant_torque.csv)")
    d.set_defaults(func=_cmd_demo_plant)

    v = sub.add_parser("validate", help="validate FMUs with fmpy")
    v.add_argument("fmus", nargs="+", type=Path)
    v.set_defaults(func=_cmd_validate)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (FileNotFoundError, ValueError) as e:
        print(f"cosim: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
