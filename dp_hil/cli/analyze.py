"""`dp-hil analyze`: metrics, the paper's figures and report.md of a recorded run."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dp_hil.cli import options

NAME = "analyze"
HELP = "metrics, the paper's figures and report.md of a bag"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="a rosbag2 bag directory (MCAP or sqlite3) or .mcap")
    options.output(p, "default: beside the bag")
    options.json_flag(p, "print the metrics JSON on stdout")
    p.add_argument(
        "--observer-gain", type=options.number(0.0, above=True), action="append", default=[],
        help="re-run the observer offline with K0 = G I (repeatable)",
    )  # fmt: skip
    options.figures(p)


def main(args: argparse.Namespace) -> int:
    from dp_hil.analysis.report import analyze_bag
    from dp_hil.provenance import describe
    from dp_hil.sim.metrics import summary_lines

    bag_dir = args.bag if args.bag.is_dir() else args.bag.parent
    out = args.out or bag_dir.parent  # runs/<run>/bag -> runs/<run>/report.md, as `run` does
    style = options.figure_style(args)
    run, metrics, report_path = analyze_bag(args.bag, out, args.observer_gain, style)
    if not run.complete:
        print(
            f"warning: {args.bag} is truncated (killed recorder?); "
            f"`dp-hil bag repair {args.bag}` makes it complete",
            file=sys.stderr,
        )
    if run.skipped:
        counts = ", ".join(f"{n} on {t}" for t, n in sorted(run.skipped.items()))
        print(f"warning: invalid records skipped: {counts}", file=sys.stderr)
    stream = sys.stderr if args.json else sys.stdout
    for line in summary_lines(run.name, metrics):
        print(line, file=stream)
    for g, est in metrics.get("observer_reestimate", {}).items():
        print(
            f"  offline observer K0 = {g} I: final |d_hat - d| "
            + ", ".join(f"{v:.2e}" for v in est["abs_error_final"])
            + f", within 1 % after {est['settling_time_1pct_s']} s",
            file=stream,
        )
    print("provenance: " + "\n  ".join(describe(run.provenance)), file=stream)
    print(f"report {report_path}", file=stream)
    if args.json:
        print(json.dumps(metrics, indent=2))
    return 0
