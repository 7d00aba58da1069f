"""`dp-hil bag info|repair`: what a bag holds; a killed recorder's bag made complete."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "bag"
HELP = "bag tools: info, repair (a killed recorder's bag)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "action", choices=("info", "repair"),
        help="info: topics, counts, complete or not; repair: complete a killed recorder's bag",
    )  # fmt: skip
    p.add_argument("bag", type=Path, help="the bag directory")


def main(args: argparse.Namespace) -> int:
    from dp_hil.bag.bagfile import read_bag, repair
    from dp_hil.provenance import describe, of_run_info

    if args.action == "repair":
        before = read_bag(args.bag)
        if before.complete:
            print(f"{args.bag} is complete; nothing to repair")
            return 0
        kept, backup = repair(args.bag)
        times = [m.log_time for m in before.messages]
        span = (max(times) - min(times)) * 1e-9 if times else 0.0
        print(f"repaired {args.bag}: {kept} messages ({span:.2f} s) kept; original in {backup}")
        return 0
    contents = read_bag(args.bag)
    print(
        f"{args.bag}: {'complete' if contents.complete else 'TRUNCATED'}, "
        f"{len(contents.messages)} messages"
    )
    for name, info in sorted(contents.topics.items()):
        print(f"  {name:40s} {info.type:40s} {info.count:8d}")
    run_info, found = of_run_info(contents.metadata)
    if run_info:
        print(
            f"run: {run_info.get('scenario')}, {run_info.get('mode')}, {run_info.get('namespace')}"
        )
    print("provenance: " + "\n  ".join(describe(found)))
    return 0
