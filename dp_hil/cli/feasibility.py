"""`dp-hil feasibility`: can the thrusters hold the scenario's steady disturbance?"""

from __future__ import annotations

import argparse

from dp_hil.cli import options

NAME = "feasibility"
HELP = "can the thrusters hold the steady disturbance?"


def add_arguments(p: argparse.ArgumentParser) -> None:
    options.scenario(p)
    p.add_argument("--strict", action="store_true", help="exit 1 when infeasible")


def main(args: argparse.Namespace) -> int:
    from dp_hil.scenario.scenario import load_scenario

    scn = load_scenario(args.scenario)
    reports = scn.feasibility()
    for label, cfg, report in reports:
        print(f"{scn.name} ({label}): {report.describe(cfg.thruster_names)}")
    ok = all(report.feasible for _, _, report in reports)
    return 0 if ok or not args.strict else 1
