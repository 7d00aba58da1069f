"""`dp-hil rerun`: a result made again from its artefact alone (a bag, a run folder or a campaign
cell), in process or through the graph, and compared signal by signal: bit for bit, or each
signal's largest deviation and what changed (dp_hil/analysis/rerun.py)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from dp_hil.cli import options

NAME = "rerun"
HELP = "make a result again from its bag, run folder or campaign cell, and compare"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("artefact", type=Path,
                   help="a bag (directory or .mcap), a run folder, a campaign cell's JSON "
                   "(<campaign out>/cells/<key>.json) or a tuning study (its folder or "
                   "front.json)")  # fmt: skip
    p.add_argument("--trial", type=options.count(0), default=None,
                   help="a tuning study's trial to make again (default its knee)")  # fmt: skip
    p.add_argument("--graph", action="store_true",
                   help="run it through the graph (default: in process)")  # fmt: skip
    options.mode(p, "lockstep", "the graph's mode with --graph (default lockstep)")
    p.add_argument("--tolerance", type=options.number(0.0), default=None, metavar="M",
                   help="the position deviation [m] a realtime recording may show against its "
                   "lockstep rerun (default 0.01; anything else: bit for bit)")  # fmt: skip
    options.domain(p)
    options.output(p, "the graph rerun's run folder (default runs/rerun/<name>)")


def main(args: argparse.Namespace) -> int:
    from dp_hil.analysis import rerun

    path = args.artefact
    if path.name == "front.json" or (path.is_dir() and (path / "front.json").exists()):
        what, signals = rerun.tune_trial(path, getattr(args, "trial", None))
        print(f"rerun {what}: in_process")
        return _verdict(None, signals, [], args.tolerance, "objectives")
    art = rerun.load(path)
    scn = art.scenario()
    mode = str(args.mode) if args.graph else "in_process"
    print(f"rerun {art.path}: {art.name}, recorded {art.mode}; again {mode}")
    if art.trajectory is None:
        signals = _cell_again(art, scn)
    else:
        again = _graph(args, scn, mode) if args.graph else _in_process(scn)
        again = rerun.as_recorded(art, again, scn)
        signals = rerun.compare(art.trajectory, again)
        if art.mode == "realtime":
            periods = rerun.off_periods(art.trajectory, again)
            shown = ", ".join(f"{t:.3f}" for t in periods[:12]) + (
                " ..." if len(periods) > 12 else ""
            )
            n = len(periods)
            where = f", from t = {shown} s" if periods else ""
            print(f"  the applied wrench off the rerun's by over 1 % in {n} period"
                  + ("s" if n != 1 else "") + where)  # fmt: skip
    changed = rerun.differences_now(art.provenance, mode)
    noun = "metrics" if art.trajectory is None else "signals"
    return _verdict(art, signals, changed, args.tolerance, noun)


def _in_process(scn: Any) -> Any:
    from dp_hil.sim.closed_loop import simulate

    return simulate(scn)


def _graph(args: argparse.Namespace, scn: Any, mode: str) -> Any:
    from dp_hil.graph.launcher import run_graph

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = (
        args.domain_id if args.domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", 0))
    )
    out = args.out or Path("runs") / "rerun" / scn.name
    return run_graph(scn, mode, out, domain, progress=None).trajectory


def _cell_again(art: Any, scn: Any) -> Any:
    from dp_hil.analysis.rerun import cell_again, compare_metrics

    if art.batch:
        print(f"  in its ensemble batch of {len(art.batch)} cells, as it was computed")
    return compare_metrics(art.metrics or {}, cell_again(art))


def _verdict(
    art: Any | None,
    signals: list[Any],
    changed: list[str],
    tolerance: float | None,
    noun: str = "signals",
) -> int:
    from dp_hil.analysis.rerun import REALTIME_TOLERANCE_M

    differ = [s for s in signals if s.deviation != 0.0]
    if not differ:
        print(f"bit-identical: all {len(signals)} {noun}")
        for line in changed:
            print(f"  (changed, without effect: {line})")
        return 0
    print(f"{len(differ)} of {len(signals)} {noun} differ; the largest deviation of each:")
    for s in sorted(differ, key=lambda s: -s.deviation):
        when = f" at t = {s.at_s:.3f} s" if s.at_s is not None else ""
        print(f"  {s.name:24s} {s.deviation:.3e} {s.unit}{when}")
    if art is None:  # a tuning trial: its objectives only
        return 0 if tolerance is not None and max(s.deviation for s in differ) <= tolerance else 1
    if art.timing:
        named = ", ".join(f"{k} {v}" for k, v in art.timing.items())
        print(f"the recording's timing ({art.mode}): {named}")
    print("what changed: " + ("; ".join(changed) if changed else "nothing recorded differs"))
    if art.mode == "realtime":
        limit = REALTIME_TOLERANCE_M if tolerance is None else tolerance
        worst = max((s.deviation for s in signals if s.name in ("x", "y")), default=0.0)
        inside = worst <= limit
        print(f"position within {limit:g} m of the lockstep rerun: {'yes' if inside else 'no'} "
              f"({worst:.3g} m)")  # fmt: skip
        return 0 if inside else 1
    if tolerance is not None:
        return 0 if max(s.deviation for s in differ) <= tolerance else 1
    return 1
