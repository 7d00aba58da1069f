"""`dp-hil bench`: the graph against the middleware (the bare chain per executor, lockstep with
and without recording, realtime at 50/100/200 Hz), or the two-host link table."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from dp_hil.cli import options

NAME = "bench"
HELP = (
    "the graph against the middleware: in-process, a bare chain per executor, lockstep with and "
    "without recording, realtime at 50/100/200 Hz (table, --json)"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    options.scenario(p, "default: paper", nargs="?", default="config/scenarios/paper.yaml")
    p.add_argument("--quick", action="store_true", help="500 steps, 5 s realtime runs")
    options.json_flag(p, "print JSON instead of the table")
    options.output(p, "write bench.md and bench.json here")
    options.domain(p)
    options.rt_priority(p)
    p.add_argument(
        "--profile", type=Path, default=None, metavar="DIR",
        help="also a lockstep run whose nodes write their CPU time per step into DIR",
    )  # fmt: skip
    p.add_argument(
        "--cprofile", action="store_true", help="with --profile: cProfile data too (<node>.prof)"
    )
    p.add_argument(
        "--links", action="store_true",
        help="instead: the link table of --split netns (delay 0/2/10 ms, jitter 1 ms, loss "
        "0/1/5 %%, reliable and best-effort sensor path; needs root)",
    )  # fmt: skip
    p.add_argument("--duration", type=options.number(0.0, above=True), default=20.0,
                   help="--links: seconds per run (default 20)")  # fmt: skip
    p.add_argument("--rate-hz", type=options.number(0.0, above=True), default=50.0,
                   help="--links: sample rate [Hz] (default 50)")  # fmt: skip


def main(args: argparse.Namespace) -> int:
    from dp_hil.graph.bench import bench, link_table, link_table_runs, table
    from dp_hil.scenario.scenario import load_scenario

    scn = load_scenario(args.scenario)
    result: Any
    if args.links:
        result = link_table_runs(
            scn, args.duration, args.rate_hz, args.domain_id, sys.stderr, args.rt_priority
        )
        text = link_table(result)
    else:
        result = bench(
            scn, args.quick, args.domain_id, sys.stderr, args.rt_priority, args.profile,
            args.cprofile,
        )  # fmt: skip
        text = table(result)
    print(json.dumps(result, indent=2) if args.json else text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench.md").write_text(text + "\n")
        (args.out / "bench.json").write_text(json.dumps(result, indent=2) + "\n")
    return 0
