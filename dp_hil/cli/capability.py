"""`dp-hil capability`: the DP capability plot, the wind speed held per direction and law."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from dp_hil.cli import options

NAME = "capability"
HELP = "DP capability polar plot: wind speed held per direction, per law"
DEFAULT_LAWS = ["backstepping+observer", "pid"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    options.scenario(p, "the vessel, sensors, limits (e.g. sea_moderate.yaml)")
    options.laws(p, f"default: {', '.join(DEFAULT_LAWS)}")
    n = options.number
    p.add_argument("--step-deg", type=n(1.0, 90.0), default=15.0, help="direction step [deg], 1-90")
    p.add_argument("--max-wind", type=n(0.0, above=True), default=30.0, help="[m/s] full scale")
    p.add_argument("--steps", type=options.count(1), default=6, help="bisection steps")
    p.add_argument("--duration", type=n(0.0, above=True), default=60.0,
                   help="per run [s] model scale")  # fmt: skip
    p.add_argument("--rate-hz", type=n(0.0, above=True), default=20.0,
                   help="sample rate of each run [Hz]")  # fmt: skip
    p.add_argument("--position-m", type=n(0.0, above=True), default=0.05,
                   help="tolerance, model scale")  # fmt: skip
    p.add_argument("--heading-deg", type=n(0.0, above=True), default=3.0,
                   help="heading tolerance [deg]")  # fmt: skip
    p.add_argument("--settle-s", type=n(0.0), default=10.0,
                   help="the tolerances apply after this [s]")  # fmt: skip
    options.dask(p)
    options.output(p, "capability.png, .md, .json (default runs/capability/<scenario>)")


def main(args: argparse.Namespace) -> int:
    from dp_hil.analysis.baselines import LAWS
    from dp_hil.campaign.capability import Tolerance, capability, polar_plot, table
    from dp_hil.campaign.runner import client_for, close_client

    names = args.law or DEFAULT_LAWS
    out = args.out or Path("runs") / "capability" / Path(args.scenario).stem
    tol = Tolerance(args.position_m, args.heading_deg, args.settle_s)
    started = time.monotonic()
    client = client_for(args.scheduler, args.workers, args.connect_timeout, args.dashboard)
    try:
        results = capability(
            Path(args.scenario), {n: LAWS[n] for n in names}, client, args.step_deg, tol,
            args.max_wind, args.steps, args.duration, args.rate_hz,
        )  # fmt: skip
    finally:
        close_client(client)
    wall = time.monotonic() - started
    out.mkdir(parents=True, exist_ok=True)
    text = table(results)
    title = (
        f"DP capability, {Path(args.scenario).stem}: wind speed held [m/s, full scale]\n"
        f"within {tol.position_m * 1e3:.0f} mm / {tol.heading_deg:g} deg (model scale)"
    )
    polar_plot(results, out / "capability.png", title)
    (out / "capability.md").write_text(f"# {title}\n\n{text}\n")
    (out / "capability.json").write_text(json.dumps(results, indent=1) + "\n")
    runs = sum(r["runs"] for rows in results.values() for r in rows)
    print(text)
    print(
        f"{runs} time-domain runs in {wall:.1f} s wall; plot {out / 'capability.png'}",
        file=sys.stderr,
    )
    return 0
