"""The DP baselines of one scenario side by side: the paper's design, without its observer, PID.

Rows (each a scenario override; all share the allocation, the thrust limits, the sea and the
sensors):
  backstepping+observer     the paper's controller and disturbance observer (eq 7-15)
  ...  no wave filter       the same with the estimator's wave model off (low pass only)
  backstepping, no observer d_hat = 0
  pid                       nonlinear PID with anti-windup (`dp_control.pid`)
Each row runs in process, or through the node graph in lockstep and/or realtime; one table of
station-keeping figures: RMS position error, max excursion, heading RMS, thrust energy, thrust
RMS and its variation, the estimate's error, deadline misses.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from dp_hil.scenario.scenario import Scenario, merged, read_scenario_data, scenario_from_dict

LAWS: dict[str, dict[str, Any]] = {
    "backstepping+observer": {"control_law": "backstepping", "observer": "nonlinear"},
    "backstepping+observer, no wave filter": {
        "control_law": "backstepping",
        "observer": "nonlinear",
        "estimator": {"wave_filter": False},
    },
    "backstepping, no observer": {"control_law": "backstepping", "observer": "none"},
    "pid": {"control_law": "pid", "observer": "none"},
}
COLUMNS = (
    ("position_rms_m", "pos RMS [mm]", 1e3),
    ("max_position_error_m", "max excursion [mm]", 1e3),
    ("heading_rms_deg", "heading RMS [deg]", 1.0),
    ("thrust_energy", "thrust energy", 1.0),
    ("thrust_rms_N", "thrust RMS [N]", 1.0),
    ("thrust_variation_rms_N", "thrust variation RMS [N]", 1.0),
    ("estimate_position_rms_m", "estimate err RMS [mm]", 1e3),
    ("saturated_fraction", "saturated", 1.0),
)


def law_scenarios(path: Path) -> list[tuple[str, Scenario]]:
    data = read_scenario_data(path)
    name = str(data.get("name", path.stem))
    return [
        (label, scenario_from_dict(merged(data, {**over, "name": f"{name}[{label}]"})))
        for label, over in LAWS.items()
    ]


def in_process(scn: Scenario) -> dict[str, Any]:
    from dp_hil.sim.closed_loop import simulate
    from dp_hil.sim.metrics import compute_metrics

    return compute_metrics(simulate(scn), scn.eta_d)


def graph(
    mode: str, out_dir: Path, domain_id: int | None, rt_priority: int = 0
) -> Callable[[Scenario], dict[str, Any]]:
    def run(scn: Scenario) -> dict[str, Any]:
        from dp_hil.graph.launcher import run_graph

        safe = "".join(c if c.isalnum() else "_" for c in scn.name)
        result = run_graph(
            scn, mode, out_dir / f"{safe}_{mode}", domain_id, progress=None, rt_priority=rt_priority
        )
        return {**result.metrics, "bag": str(result.out_dir / "bag")}

    return run


def _cell(value: Any, factor: float) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value * factor:.3g}"
    return str(value)


def table(rows: list[tuple[str, str, dict[str, Any]]]) -> str:
    """rows: (law, how it ran, metrics)."""
    head = "| law | run | " + " | ".join(t for _, t, _ in COLUMNS) + " | deadline misses |"
    lines = [head, "|---" * (len(COLUMNS) + 3) + "|"]
    for law, how, m in rows:
        cells = " | ".join(_cell(m.get(k), f) for k, _, f in COLUMNS)
        misses = m.get("graph", {}).get("deadline_misses")
        lines.append(f"| {law} | {how} | {cells} | {_cell(misses, 1.0)} |")
    return "\n".join(lines)
