"""`dp-hil replay`: a bag's raw messages republished with their recorded timing and QoS."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from dp_hil.cli import options

NAME = "replay"
HELP = "republish a bag with its recorded timing"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="the bag directory (MCAP or sqlite3)")
    p.add_argument(
        "--speed", type=options.number(0.0, above=True), default=1.0,
        help="time scale (2 = twice as fast; default 1)",
    )  # fmt: skip
    p.add_argument("--topics", nargs="+", default=[], help="only these topics")
    p.add_argument("--clock", action="store_true", help="publish /clock from the bag time")
    options.domain(p)
    p.add_argument(
        "--wait-subscribers", type=options.count(0), default=0,
        help="start once every topic has this many subscribers",
    )  # fmt: skip


def main(args: argparse.Namespace) -> int:
    from dp_hil.bag.replay import replay

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    sent = replay(
        args.bag, args.speed, args.topics, args.clock, args.domain_id, args.wait_subscribers
    )
    print(f"replayed {sent} messages from {args.bag}", file=sys.stderr)
    return 0
