"""dp_hil: dynamic positioning of CyberShip II as a ROS 2 HIL node graph, and its Python API.

    import dp_hil
    scn = dp_hil.load_scenario("config/scenarios/paper.yaml")   # a Scenario (validated)
    traj = dp_hil.simulate(scn)              # in one process, no ROS: a Trajectory
    result = dp_hil.run_graph(scn, "lockstep", out_dir=Path("runs/x"))  # the node graph
    run = dp_hil.load_run(Path("runs/x/bag"))      # a recorded bag (MCAP or sqlite3)
    metrics = dp_hil.compute_metrics(traj, scn.eta_d)
    traj.columns()                           # {"x": ("m", array), "T_bow": ("N", array), ...}

docs/api.md documents each; examples/paper_api.py uses them. Importing this package stays
cheap and ROS-free: each name is imported on first use (run_graph and load_run need rclpy).
"""

from __future__ import annotations

import importlib
from typing import Any

_API = {
    "load_scenario": "dp_hil.scenario.scenario",
    "Scenario": "dp_hil.scenario.scenario",
    "simulate": "dp_hil.sim.closed_loop",
    "Trajectory": "dp_hil.sim.trajectory",
    "compute_metrics": "dp_hil.sim.metrics",
    "run_graph": "dp_hil.graph.launcher",
    "RunResult": "dp_hil.graph.launcher",
    "RunError": "dp_hil.graph.launcher",
    "load_run": "dp_hil.analysis.runs",
    "RecordedRun": "dp_hil.analysis.runs",
    "all_figures": "dp_hil.analysis.figures",
    "FigureStyle": "dp_hil.analysis.figures",
}
__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'dp_hil' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
