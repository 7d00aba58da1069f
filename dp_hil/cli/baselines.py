"""`dp-hil baselines`: the control laws side by side on a scenario (in process or through the
graph)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from dp_hil.cli import options

NAME = "baselines"
HELP = "backstepping+observer / without wave filter / without observer / PID on a scenario"
RUNS = ("simulate", "lockstep", "realtime")


def add_arguments(p: argparse.ArgumentParser) -> None:
    options.scenario(p)
    p.add_argument(
        "--run", action="append", choices=RUNS, default=None,
        help="how each law runs: simulate (in process), lockstep, realtime; repeatable "
        "(default: simulate)",
    )  # fmt: skip
    options.laws(p, "default: every row")
    options.timing(p)
    options.domain(p)
    options.rt_priority(p)
    options.output(p, "write the table and the runs here")


def main(args: argparse.Namespace) -> int:
    from dp_hil.analysis.baselines import graph, in_process, law_scenarios, table
    from dp_hil.graph.graph_run import RunError
    from dp_hil.progress import Progress

    how = args.run or ["simulate"]
    out = args.out or Path("runs") / "baselines"
    runners: dict[str, Any] = {
        h: in_process if h == "simulate" else graph(h, out, args.domain_id, args.rt_priority)
        for h in how
    }
    scenarios = law_scenarios(Path(args.scenario))
    if args.law is not None:
        scenarios = [(n, s) for n, s in scenarios if n in args.law]
    rows, failed = [], []
    bar = Progress(len(scenarios) * len(runners), 0, sys.stderr, "baselines", "runs")
    for law, scn in scenarios:
        scn = scn.with_timing(args.duration, args.rate_hz)
        for h, runner in runners.items():
            try:
                rows.append((law, h, runner(scn)))
            except RunError as exc:
                failed.append(f"{law} ({h})")
                print(f"\n  FAILED {law} ({h}): {exc}", file=sys.stderr, flush=True)
                bar.update(f"{law} ({h})", False)
                continue
            bar.update(f"{law} ({h})", True)
    text = table(rows)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "baselines.md").write_text(text + "\n")
    (out / "baselines.json").write_text(
        json.dumps([{"law": law, "run": h, **m} for law, h, m in rows], indent=2) + "\n"
    )
    if failed:
        print(f"runs that failed: {failed}", file=sys.stderr)
        return 1
    return 0
