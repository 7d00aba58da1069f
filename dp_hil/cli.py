"""`dp-hil` command line: simulate (in-process), run (node graph)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dp_hil.metrics import compute_metrics, summary_lines
from dp_hil.scenario import Scenario, load_scenario


def _timing_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML, e.g. config/scenarios/paper.yaml")
    p.add_argument("--duration", type=float, default=None, help="override duration_s [s]")
    p.add_argument("--rate-hz", type=float, default=None, help="override rate_hz [Hz]")
    p.add_argument("--json", action="store_true", help="print the metrics JSON on stdout")
    p.add_argument("--out", type=Path, default=None, help="directory for the run's artefacts")


def _load(args: argparse.Namespace) -> Scenario:
    return load_scenario(args.scenario).with_timing(args.duration, args.rate_hz)


def report(scn: Scenario, metrics: dict[str, Any], as_json: bool) -> None:
    """Human summary (stderr when JSON goes to stdout) and the metrics JSON."""
    stream = sys.stderr if as_json else sys.stdout
    for line in summary_lines(scn.name, metrics):
        print(line, file=stream)
    if as_json:
        print(json.dumps(metrics, indent=2))


def cmd_simulate(args: argparse.Namespace) -> int:
    from dp_hil.closed_loop import simulate

    scn = _load(args)
    traj = simulate(scn)
    metrics = compute_metrics(traj, scn.eta_d)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        traj.save_npz(str(args.out / "trajectory.npz"))
        (args.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    report(scn, metrics, args.json)
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from dp_hil.launcher import RunError, run_graph

    scn = _load(args)
    try:
        result = run_graph(
            scn,
            mode=args.mode,
            out_dir=args.out,
            domain_id=args.domain_id,
            namespace=args.namespace,
            progress=None if args.quiet else sys.stderr,
        )
    except RunError as exc:
        print(f"dp-hil run: error: {exc}", file=sys.stderr)
        return 1
    graph = result.metrics["graph"]
    stream = sys.stderr if args.json else sys.stdout
    print(
        f"graph run ({graph['mode']}): {graph['wall_time_s']:.1f} s wall, "
        f"real-time factor {graph['real_time_factor']:.2f}, deadline misses "
        f"{graph['deadline_misses']}, loop latency p50 {graph['latency_p50_ms']} ms / "
        f"p99 {graph['latency_p99_ms']} ms; artefacts in {result.out_dir}",
        file=stream,
    )
    report(scn, result.metrics, args.json)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dp-hil", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p_sim = sub.add_parser("simulate", help="run a scenario in one process (no ROS)")
    _timing_args(p_sim)
    p_sim.set_defaults(func=cmd_simulate)
    p_run = sub.add_parser(
        "run", help="run a scenario through the node graph (one process per node)"
    )
    _timing_args(p_run)
    p_run.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: plant owns /clock, deterministic; realtime: wall clock",
    )
    p_run.add_argument(
        "--domain-id",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID for all processes (default: the environment's)",
    )
    p_run.add_argument("--namespace", default="/cs2", help="vessel namespace (default /cs2)")
    p_run.add_argument("--quiet", action="store_true", help="no progress lines")
    p_run.set_defaults(func=cmd_run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ValueError as exc:
        print(f"dp-hil {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
