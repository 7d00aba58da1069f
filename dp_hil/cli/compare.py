"""`dp-hil compare`: two recorded runs overlaid."""

from __future__ import annotations

import argparse
from pathlib import Path

from dp_hil.cli import options

NAME = "compare"
HELP = "overlay two recorded runs"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag_a", type=Path, help="run A's bag (its colour on every panel)")
    p.add_argument("bag_b", type=Path, help="run B's bag")
    options.output(p, "default: ./compare")
    options.figures(p)


def main(args: argparse.Namespace) -> int:
    from dp_hil.analysis.report import compare_bags

    out = args.out or Path("compare")
    metrics, path = compare_bags(args.bag_a, args.bag_b, out, options.figure_style(args))
    for key in ("final_position_error_m", "settling_time_s", "iae_position", "thrust_energy"):
        print(f"{key:24s} A {metrics['A'][key]!s:>24}  B {metrics['B'][key]!s:>24}")
    print(f"overlay {path}")
    return 0
