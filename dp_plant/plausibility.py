"""Is the simulated vessel still somewhere a vessel can be? (ROS-free; the plant node and the
in-process loops ask it after every step.)

A run whose vessel leaves every plausible state (a gain that blew the loop up, an absurd load
that got through) is not a result: it must end as a failed run with the reason, not exit 0 with
a trajectory at 1e300 m. Plausible: every value finite; within max_distance_m of where it
started; speed through the water below max_speed_mps; yaw rate below max_yaw_rate_deg_s.
The load bound for the parameters is the same idea: a constant disturbance that would accelerate
the free hull by more than 1 g (in yaw, 1 g rad/s^2) is not a sea.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.vessel import VesselModel

GRAVITY = 9.81  # [m/s^2]


class ImplausibleRun(RuntimeError):
    """The vessel left every plausible state; the message says when and why."""


@dataclass(frozen=True)
class Plausible:
    """Bounds of a plausible vessel state (full or model scale alike: the vessel's own)."""

    max_distance_m: float = 1000.0  # from the initial position
    max_speed_mps: float = 50.0  # |(u, v)|, about 100 knots
    max_yaw_rate_deg_s: float = 360.0  # a turn per second

    def __post_init__(self) -> None:
        for name in ("max_distance_m", "max_speed_mps", "max_yaw_rate_deg_s"):
            value = np.asarray(getattr(self, name), dtype=float)  # per member in an ensemble
            if not (np.all(np.isfinite(value)) and np.all(value > 0.0)):
                raise ValueError(f"plausible.{name} must be a finite number > 0, got {value!r}")


def _finite(values: Iterable[Any]) -> bool:
    return all(bool(np.all(np.isfinite(np.asarray(v, dtype=float)))) for v in values)


def implausible(bounds: Plausible, eta0: FloatArray, step: Any) -> str:
    """Why the state after a plant step (dp_plant.plant.PlantStep) is not plausible ("": it is).
    Batched steps (..., 3) are judged member by member; the first implausible one is named.
    Called after every step: one vessel's plausible state is decided in a few float
    operations (NaN and inf spread through the sums), only a doubt takes the full look."""
    state = step.state
    if np.ndim(state.eta) == 1 and _plainly_plausible(bounds, eta0, step):
        return ""
    parts = {
        "eta": state.eta,
        "nu": state.nu,
        "applied thrust": step.u_applied,
        "disturbance": step.d,  # (the environment's parts are NaN where a part is absent)
    }
    for name, value in parts.items():
        if not _finite([value]):
            return f"non-finite {name}: {np.asarray(value).tolist()}"
    eta, nu = np.asarray(state.eta, float), np.asarray(state.nu, float)
    distance = np.hypot(eta[..., 0] - eta0[..., 0], eta[..., 1] - eta0[..., 1])
    speed = np.hypot(nu[..., 0], nu[..., 1])
    yaw_rate = np.degrees(np.abs(nu[..., 2]))
    for what, value, limit, unit in (
        ("from its start", distance, bounds.max_distance_m, "m (plausible.max_distance_m)"),
        ("speed", speed, bounds.max_speed_mps, "m/s (plausible.max_speed_mps)"),
        ("yaw rate", yaw_rate, bounds.max_yaw_rate_deg_s, "deg/s (plausible.max_yaw_rate_deg_s)"),
    ):
        values = np.atleast_1d(np.asarray(value, dtype=float))
        limits = np.broadcast_to(np.asarray(limit, dtype=float).reshape(-1), values.shape)
        over = values > limits
        if np.any(over):
            i = int(np.argmax(over))
            worst, bound = float(values[i]), float(limits[i])
            member = "" if np.ndim(value) == 0 else f" (member {i})"
            return f"{what} {worst:.4g} beyond {bound:g} {unit}{member}"
    return ""


def _plainly_plausible(bounds: Plausible, eta0: FloatArray, step: Any) -> bool:
    eta, nu, u, d = step.state.eta, step.state.nu, step.u_applied, step.d
    dx, dy = float(eta[0] - eta0[0]), float(eta[1] - eta0[1])
    speed2, yaw_rate = float(nu[0] * nu[0] + nu[1] * nu[1]), abs(float(nu[2]))
    finite = math.isfinite(float(eta[2]) + float(u @ u) + float(d @ d) + dx + dy + speed2)
    return (
        finite
        and dx * dx + dy * dy <= float(bounds.max_distance_m) ** 2
        and speed2 <= float(bounds.max_speed_mps) ** 2
        and math.degrees(yaw_rate) <= float(bounds.max_yaw_rate_deg_s)
    )


def plausible_load(name: str, load: FloatArray, model: VesselModel) -> FloatArray:
    """A constant load [N, N, N m] that would not accelerate the free hull by more than 1 g."""
    limit = GRAVITY * np.abs(np.diag(model.M))
    over = np.abs(load) > limit
    if np.any(over):
        raise ValueError(
            f"{name} = {np.asarray(load).tolist()} is not a sea: it would accelerate the free "
            f"hull by more than 1 g (limits g M_ii = {np.round(limit, 4).tolist()} [N, N, N m])"
        )
    return load
