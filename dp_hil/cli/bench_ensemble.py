"""`dp-hil bench-ensemble`: vessel-steps/s of the single loop and of the ensemble loop."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dp_hil.cli import options

NAME = "bench-ensemble"
HELP = "vessel-steps/s of the single loop and of the ensemble loop (N vessels at once)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario", nargs="*",
        default=["config/scenarios/paper.yaml", "config/scenarios/sea_moderate.yaml"],
        help="scenario YAMLs (default: paper and sea_moderate)",
    )  # fmt: skip
    p.add_argument("--sizes", type=options.sizes, default=[1, 16, 256],
                   help="batch sizes (default 1,16,256)")  # fmt: skip
    p.add_argument("--duration", type=options.number(0.0, above=True), default=10.0,
                   help="simulated s per run")  # fmt: skip
    p.add_argument("--no-breakdown", action="store_true", help="skip the profile")
    options.json_flag(p, "print the figures as JSON on stdout")
    options.output(p, "write bench_ensemble.md and bench_ensemble.json here")


def main(args: argparse.Namespace) -> int:
    from dp_hil.scenario.scenario import load_scenario
    from dp_hil.sim.bench import benchmark, breakdown, breakdown_table, table

    paths = [Path(p) for p in args.scenario]
    for p in paths:
        load_scenario(p)  # bad input fails before anything is timed
    rows = []
    for p in paths:
        rows.append(benchmark(p, args.sizes, args.duration))
        print(f"  done {p.stem}", file=sys.stderr, flush=True)
    text = table(rows, args.sizes)
    if not args.no_breakdown:
        for p in paths:
            ends = sorted({args.sizes[0], args.sizes[-1]})
            shares = {n: breakdown(p, n, min(args.duration, 5.0)) for n in ends}
            text += "\n\n" + breakdown_table(p.stem, shares)
    print(json.dumps(rows, indent=2) if args.json else text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench_ensemble.md").write_text(text + "\n")
        (args.out / "bench_ensemble.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0
