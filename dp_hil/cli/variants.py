"""`dp-hil variants`: the allocation x observer variants of a scenario, side by side."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dp_hil.cli import options

NAME = "variants"
HELP = "allocation x observer variants table of a scenario"


def add_arguments(p: argparse.ArgumentParser) -> None:
    options.scenario(p)
    p.add_argument("--graph", action="store_true", help="through the node graph (lockstep)")
    p.add_argument("--duration", type=options.number(0.0, above=True), default=None,
                   help="override duration_s [s]")  # fmt: skip
    options.domain(p)
    options.output(p, "write variants.md, .json here (--graph: the bags)")


def main(args: argparse.Namespace) -> int:
    from dp_hil.analysis.variants import graph_runner, run_in_process, table, variant_scenarios
    from dp_hil.graph.graph_run import RunError
    from dp_hil.progress import Progress

    runner = (
        graph_runner(args.out or Path("runs") / "variants", args.domain_id)
        if args.graph
        else run_in_process
    )
    rows, failed = [], []
    variants = variant_scenarios(Path(args.scenario))
    bar = Progress(len(variants), 0, sys.stderr, "variants", "variants")
    for name, scn in variants:
        scn = scn.with_timing(args.duration, None)
        try:
            rows.append((name, runner(scn)))
        except RunError as exc:
            failed.append(name)
            print(f"\n  FAILED {name}: {exc}", file=sys.stderr, flush=True)
            bar.update(name, False)
            continue
        bar.update(name, True)
    text = table(rows)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "variants.md").write_text(text + "\n")
        (args.out / "variants.json").write_text(json.dumps(dict(rows), indent=2) + "\n")
    if failed:
        print(f"variants that could not run: {failed}", file=sys.stderr)
        return 1
    return 0
