"""Variants of one scenario: allocation x observer/compensation, one table row each.

Rows of the saturation study: allocation clip (eq 22) / scale / qp, crossed with
  eq8        observer fed the commanded force (eq 8 used under saturation),
  eq24       observer fed the applied force (eq 24),
  eq24+fuzzy eq 24 with the fuzzy compensator and eps term (eq 25-28),
  +refmodel  all of that behind the reference model,
  eq8+refmodel  (beyond the paper) eq 8 behind the reference model.
Run in process (exactly what the lockstep graph reproduces) or through the node graph.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from dp_common.choices import Mode
from dp_hil.scenario.scenario import Scenario, merged, read_scenario_data, scenario_from_dict

ALLOCATIONS = ("clip", "scale", "qp")
# label -> (observer thrust input, fuzzy compensator, reference model)
_OBSERVER_ROWS: dict[str, tuple[str, bool, bool]] = {
    "eq8": ("commanded", False, False),
    "eq24": ("applied", False, False),
    "eq24+fuzzy": ("applied", True, False),
    "+refmodel": ("applied", True, True),
    # beyond the paper's matrix: does a setpoint the thrusters can follow rescue eq 8?
    "eq8+refmodel": ("commanded", False, True),
}
OBSERVER_VARIANTS: dict[str, dict[str, Any]] = {
    label: {
        "observer_thrust": thrust,
        "fuzzy": {"enabled": fuzzy},
        "reference_model": {"enabled": reference},
    }
    for label, (thrust, fuzzy, reference) in _OBSERVER_ROWS.items()
}
COLUMNS = (
    ("settling_time_s", "settle [s]"),
    ("iae_position", "IAE [m s]"),
    ("peak_overshoot_m", "overshoot [m]"),
    ("final_position_error_m", "final |e| [m]"),
    ("final_heading_error_deg", "final psi err [deg]"),
    ("thrust_energy", "energy"),
    ("saturated_fraction", "saturated"),
    ("dhat_error_final", "final |d_hat - d|"),
    ("omega_hat_max_abs", "max |omega_hat|"),
)


def variant_scenarios(path: Path) -> list[tuple[str, Scenario]]:
    data = read_scenario_data(path)
    out = []
    for alloc in ALLOCATIONS:
        for label, overrides in OBSERVER_VARIANTS.items():
            name = f"{alloc}/{label}"
            variant = merged(
                data,
                {
                    **overrides,
                    "allocation": {"method": alloc},
                    "name": f"{data.get('name', path.stem)}[{name}]",
                },
            )
            out.append((name, scenario_from_dict(variant, name=name)))
    return out


BOUNDED_HORIZON_S = 600.0


def not_growing(signal: np.ndarray) -> bool:
    """Finite, and its peak over the last third is no larger than over the middle third."""
    if not np.all(np.isfinite(signal)):
        return False
    n = len(signal)
    middle, last = np.abs(signal[n // 3 : 2 * n // 3]), np.abs(signal[2 * n // 3 :])
    return bool(last.max() <= 1.05 * middle.max() + 1e-9)


def growing_signals(scn: Scenario, horizon_s: float = BOUNDED_HORIZON_S) -> list[str]:
    """The loop's signals that are not finite or still grow when the scenario runs horizon_s.

    In process (the lockstep graph reproduces it to 1e-9), so the verdict does not hang on
    whether a slow wind-up happens to show inside the table's own, shorter run.
    """
    from dp_hil.sim.closed_loop import simulate_with_adaptation

    long_run = scn.with_timing(duration_s=max(horizon_s, scn.duration_s))
    traj, adaptive = simulate_with_adaptation(long_run)
    signals = {
        "position": np.linalg.norm(traj.eta[:, :2] - scn.eta_d[:2], axis=1),
        "nu": np.linalg.norm(traj.nu, axis=1),
        "d_hat": np.linalg.norm(traj.d_hat, axis=1),
        "tau_cmd": np.linalg.norm(traj.tau_cmd, axis=1),
        "omega_hat": adaptive[:, 0],
        "eps_hat": adaptive[:, 1],
    }
    return [name for name, signal in signals.items() if not not_growing(signal)]


def row_metrics(
    metrics: dict[str, Any], omega_peak: float | None, growing: list[str], horizon_s: float
) -> dict[str, Any]:
    d_hat, d_true = np.asarray(metrics["dhat_final"]), np.asarray(metrics["d_true_final"])
    finite = all(
        isinstance(metrics[k], (int, float)) and math.isfinite(metrics[k])
        for k in ("iae_position", "thrust_energy", "final_position_error_m")
    )
    return {
        **metrics,
        "dhat_error_final": float(np.linalg.norm(d_hat - d_true)),
        "omega_hat_max_abs": omega_peak,
        "growing": growing,
        "bounded_horizon_s": horizon_s,
        "bounded": finite and not growing,
    }


def run_in_process(scn: Scenario, horizon_s: float = BOUNDED_HORIZON_S) -> dict[str, Any]:
    from dp_hil.sim.closed_loop import simulate_with_adaptation
    from dp_hil.sim.metrics import compute_metrics

    traj, adaptive = simulate_with_adaptation(scn)
    metrics = compute_metrics(traj, scn.eta_d)
    omega_peak = float(adaptive[:, 0].max(initial=0.0))
    return row_metrics(metrics, omega_peak, growing_signals(scn, horizon_s), horizon_s)


def graph_runner(out_dir: Path, domain_id: int | None) -> Callable[[Scenario], dict[str, Any]]:
    def run(scn: Scenario) -> dict[str, Any]:
        from dp_hil.graph.launcher import run_graph

        safe = scn.name.replace("/", "_").replace("[", "_").replace("]", "").replace("+", "p")
        result = run_graph(scn, Mode.LOCKSTEP, out_dir / safe, domain_id, progress=None)
        metrics = row_metrics(
            result.metrics,
            result.metrics["graph"]["omega_hat_max_abs"],
            growing_signals(scn),
            BOUNDED_HORIZON_S,
        )
        metrics["bag"] = str(result.out_dir / "bag")
        return metrics

    return run


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def table(rows: list[tuple[str, dict[str, Any]]]) -> str:
    horizons = sorted({m["bounded_horizon_s"] for _, m in rows}) or [BOUNDED_HORIZON_S]
    horizon = " / ".join(f"{h:.0f} s" for h in horizons)
    head = (
        "| variant | "
        + " | ".join(title.replace("|", "\\|") for _, title in COLUMNS)
        + f" | bounded ({horizon}) |"
    )
    sep = "|---" * (len(COLUMNS) + 2) + "|"
    lines = [head, sep]
    for name, m in rows:
        cells = " | ".join(_cell(m.get(key)) for key, _ in COLUMNS)
        verdict = "yes" if m["bounded"] else "NO: " + ", ".join(m["growing"]) + " grow"
        lines.append(f"| {name} | {cells} | {verdict} |")
    return "\n".join(lines)
