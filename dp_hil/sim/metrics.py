"""Run metrics (the JSON of `dp-hil simulate` / `run` / `analyze`) from a Trajectory."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dp_common.arrays import FloatArray
from dp_hil.sim.trajectory import Trajectory
from dp_plant.environment import PART_NAMES

# Settling band of the issue tracker's acceptance: 5 cm and 1 degree.
SETTLE_POSITION_M = 0.05
SETTLE_HEADING_DEG = 1.0


def errors(traj: Trajectory, eta_d: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Position error norm [m] and wrapped absolute heading error [deg], each (N+1,)."""
    pos = np.hypot(traj.eta[:, 0] - eta_d[0], traj.eta[:, 1] - eta_d[1])
    head = np.abs((traj.eta[:, 2] - eta_d[2] + math.pi) % (2.0 * math.pi) - math.pi)
    return pos, np.degrees(head)


def settling_time(t: FloatArray, inside: np.ndarray) -> float | None:
    """Time of the last entry into the band; None when the run ends outside it."""
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def overshoot(traj: Trajectory, eta_d: FloatArray) -> float:
    """How far [m] the vessel went past the setpoint along its initial approach direction."""
    approach = eta_d[:2] - traj.eta[0, :2]
    norm = float(np.linalg.norm(approach))
    if norm == 0.0:
        return 0.0
    beyond = (traj.eta[:, :2] - eta_d[:2]) @ (approach / norm)
    return float(max(0.0, beyond.max()))


def saturated_fraction(traj: Trajectory) -> float:
    """Share of samples whose applied generalized force differs from the controller's demand."""
    if len(traj.tau_cmd) == 0:
        return 0.0
    gap = np.linalg.norm(traj.tau_cmd - traj.tau_applied, axis=1)
    return float(np.mean(gap > 1e-6 * (1.0 + np.linalg.norm(traj.tau_cmd, axis=1))))


def wave_motion(traj: Trajectory) -> FloatArray:
    """The wave-frequency motion [m, m, rad] over each period (N, 3); zeros without waves."""
    cols = [PART_NAMES.index(f"waves.{a}") for a in ("x_m", "y_m", "psi_rad")]
    return np.nan_to_num(traj.environment[:, cols]) if len(traj.environment) else np.zeros((0, 3))


def _rms(x: FloatArray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else 0.0


def station_keeping(traj: Trajectory, eta_d: FloatArray) -> dict[str, Any]:
    """RMS of the position error [m] and heading error [deg] (true pose, wave motion included),
    of the thrust [N] (all thrusters) and of its variation about the run's mean (the part wave
    filtering is for), and of the estimate's position error against the true low-frequency
    position [m] (eta_hat against eta - eta_w)."""
    pos, head = errors(traj, eta_d)
    u = traj.u_applied
    n = len(u)
    low_frequency = traj.eta[:n] - wave_motion(traj)
    est = traj.eta_hat[:n, :2] - low_frequency[:, :2]
    return {
        "position_rms_m": _rms(pos),
        "heading_rms_deg": _rms(head),
        "thrust_rms_N": float(np.sqrt(np.mean(np.sum(u**2, axis=1)))) if n else 0.0,
        "thrust_variation_rms_N": (
            float(np.sqrt(np.mean(np.sum((u - u.mean(axis=0)) ** 2, axis=1)))) if n else 0.0
        ),
        "estimate_position_rms_m": (
            float(np.sqrt(np.mean(np.sum(est**2, axis=1)))) if np.all(np.isfinite(est)) else None
        ),
    }


def last_finite(rows: FloatArray) -> list[float] | None:
    """The last row without NaN: a bag cut by Ctrl-C may lack the estimate or the truth of its
    last samples (the nodes stop one after the other); None when no row is whole."""
    if not len(rows):
        return None
    whole = np.flatnonzero(np.all(np.isfinite(rows), axis=1))
    return [float(v) for v in rows[whole[-1]]] if whole.size else None


def compute_metrics(traj: Trajectory, eta_d: FloatArray) -> dict[str, Any]:
    """The run's metrics; a sample a record lacks (NaN) counts nowhere, so a bag of a native
    run stopped by Ctrl-C still gives finite metrics wherever it has the data."""
    pos, head = errors(traj, eta_d)
    inside = (pos < SETTLE_POSITION_M) & (head < SETTLE_HEADING_DEG)
    dt = np.diff(traj.t)
    u = traj.u_applied
    return {
        "final_position_error_m": float(pos[-1]),
        "final_heading_error_deg": float(head[-1]),
        "settling_time_s": settling_time(traj.t, inside),
        "iae_position": float(np.sum(pos[:-1] * dt)),
        "max_abs_thrust_N": {
            name: float(np.nanmax(np.abs(u[:, i]))) if np.any(np.isfinite(u[:, i])) else 0.0
            for i, name in enumerate(traj.thruster_names)
        },
        "thrust_energy": float(np.nansum(np.sum(np.abs(u) ** 1.5, axis=1) * dt)),
        "dhat_final": last_finite(traj.d_hat) or [math.nan] * 3,
        "d_true_final": last_finite(traj.d_true),
        "max_position_error_m": float(pos.max()),
        "peak_overshoot_m": overshoot(traj, eta_d),
        "saturated_fraction": saturated_fraction(traj),
        "duration_s": float(traj.t[-1] - traj.t[0]),
        "samples": int(traj.t.size),
        **station_keeping(traj, eta_d),
    }


def summary_lines(name: str, metrics: dict[str, Any]) -> list[str]:
    """A short human summary of a metrics dict."""
    settle = metrics["settling_time_s"]
    dhat = metrics["dhat_final"]
    d_true = metrics["d_true_final"] or [float("nan")] * 3
    return [
        f"scenario {name}: {metrics['duration_s']:.2f} s, {metrics['samples']} samples",
        f"  final error      {metrics['final_position_error_m']:.3e} m, "
        f"{metrics['final_heading_error_deg']:.3e} deg",
        "  settling (5 cm, 1 deg) "
        + ("not settled" if settle is None else f"{settle:.2f} s")
        + f", IAE {metrics['iae_position']:.3f} m s",
        "  max |thrust|     "
        + ", ".join(f"{k} {v:.2f} N" for k, v in metrics["max_abs_thrust_N"].items())
        + f", energy {metrics['thrust_energy']:.2f}",
        "  d_hat - d        "
        + ", ".join(f"{a - b:+.2e}" for a, b in zip(dhat, d_true, strict=True)),
    ]
