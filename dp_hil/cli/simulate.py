"""`dp-hil simulate`: a scenario in one process (the cores wired together, no ROS)."""

from __future__ import annotations

import argparse
import json

from dp_hil.cli import options
from dp_hil.cli.common import load

NAME = "simulate"
HELP = "run a scenario in one process (no ROS)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    options.scenario(p)
    options.timing(p)
    options.json_flag(p, "print the metrics JSON on stdout")
    options.output(p, "write trajectory.npz and metrics.json here")
    p.add_argument(
        "--strict", action="store_true",
        help="refuse a scenario whose steady disturbance the thrusters cannot hold",
    )  # fmt: skip


def main(args: argparse.Namespace) -> int:
    from dp_hil.provenance import RUN_INFO, collect
    from dp_hil.scenario.params_file import params_yaml
    from dp_hil.sim.closed_loop import simulate
    from dp_hil.sim.metrics import compute_metrics

    scn = load(args)
    traj = simulate(scn)
    metrics = compute_metrics(traj, scn.eta_d)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        traj.save_npz(str(args.out / "trajectory.npz"))
        (args.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        run_info = {"scenario": scn.name, "mode": "in_process", "parameters": scn.params,
                    "provenance": collect("in_process")}  # fmt: skip
        (args.out / RUN_INFO).write_text(params_yaml(run_info))
    options.report(scn.name, metrics, args.json)
    return 0
