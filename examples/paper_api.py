"""The paper scenario from Python: in one process, through the node graph, from its bag.

    .venv/bin/python examples/paper_api.py              # in process only (no ROS), ~2 s
    .venv/bin/python examples/paper_api.py --graph      # also the ROS 2 graph in lockstep

Writes <out>/figures (PNG and PDF; both runs overlaid with --graph) and prints the metrics and
the final state with units. The API: docs/api.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import dp_hil

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--graph", action="store_true", help="also run the node graph")
    parser.add_argument("--out", type=Path, default=Path("runs/example"), help="output folder")
    args = parser.parse_args()

    scn = dp_hil.load_scenario(ROOT / "config" / "scenarios" / "paper.yaml")
    traj = dp_hil.simulate(scn)  # the reference loop: the same cores, no ROS
    metrics = dp_hil.compute_metrics(traj, scn.eta_d)
    print(f"in process: settled after {metrics['settling_time_s']} s, final position error "
          f"{metrics['final_position_error_m']:.2e} m")
    for name, (unit, values) in traj.columns().items():
        if name in ("x", "y", "psi", "d_hat_X", "d_hat_Y", "d_hat_N", "T_bow"):
            print(f"  {name:8s} final {values[-1]: .6f} {unit}")

    series = [("in process", traj, scn.eta_d)]
    if args.graph:
        result = dp_hil.run_graph(scn, "lockstep", out_dir=args.out / "graph", progress=None)
        run = dp_hil.load_run(result.out_dir / "bag")  # what the bag holds, read back
        deviation = max(traj.max_deviation(run.trajectory).values())
        print(f"graph: real-time factor {result.metrics['graph']['real_time_factor']:.2f}, "
              f"largest deviation from the in-process loop {deviation:.1e}")
        series.append(("node graph (bag)", run.trajectory, run.eta_d))

    style = dp_hil.FigureStyle(formats=("png", "pdf"), dpi=150)
    paths = dp_hil.all_figures(series, args.out / "figures", style=style,
                               thrusters=scn.plant.config.thrusters)
    print(f"figures: {', '.join(p.name for p in paths)} (and .pdf) in {args.out / 'figures'}")


if __name__ == "__main__":
    main()
