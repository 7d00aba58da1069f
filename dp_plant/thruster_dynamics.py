"""What the thrusters really deliver: the commanded thrust and angle reached through each
thruster's dynamics (ROS-free; one vessel (n,) or a batch (N, n)).

Per thruster, over a step h (the plant's RK4 sub-step):
- the target thrust is the command within [-astern, ahead] (0 for a failed thruster);
- first-order response: T <- T + (target - T) (1 - exp(-h / time_constant)) (at once if 0);
- rate limit: the change of T within +/- rate_limit h;
- an azimuth turns towards its commanded angle at most slew_rate h (within its angle range);
- a failed thruster (its breaker tripped) gives 0 at once and its angle stays where it is.
The generalized force of a step is B(angles) T at the step's end (the force the hull feels
while the thrusters settle), so a lagging thruster gives its lag to the vessel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.thrusters import ROUND_S, Thruster, astern_limits, thrust_limits


@dataclass(frozen=True, eq=False)
class Actuators:
    """The thrusters' delivered thrust [N] and angle [rad], and which have failed; (n,) for
    one vessel, (N, n) for a batch."""

    thrust: FloatArray
    angle: FloatArray
    failed: FloatArray  # bool


@dataclass(frozen=True, eq=False)
class ThrusterModel:
    """The per-thruster constants of the dynamics, as arrays (n,)."""

    ahead: FloatArray
    astern: FloatArray
    time_constant: FloatArray
    rate_limit: FloatArray
    slew: FloatArray  # inf: instant; 0 for a fixed or tunnel thruster (it never turns)
    low: FloatArray  # angle range (-inf, inf: free)
    high: FloatArray
    rotates: FloatArray  # bool

    @staticmethod
    def of(thrusters: Sequence[Thruster]) -> ThrusterModel:
        def column(values: list[float]) -> FloatArray:
            return np.array(values, dtype=float)

        return ThrusterModel(
            thrust_limits(thrusters),
            astern_limits(thrusters),
            column([t.time_constant_s for t in thrusters]),
            column([t.rate_limit_N_s for t in thrusters]),
            column([t.slew_rate if t.rotates else 0.0 for t in thrusters]),
            column([t.angle_range[0] if t.angle_range else -math.inf for t in thrusters]),
            column([t.angle_range[1] if t.angle_range else math.inf for t in thrusters]),
            np.array([t.rotates for t in thrusters], dtype=bool),
        )


def dynamic(thrusters: Sequence[Thruster]) -> bool:
    """Does any thruster lag, rate-limit or turn (else the plant applies eq 22 at once)?"""
    return any(
        t.rotates or t.time_constant_s > 0.0 or math.isfinite(t.rate_limit_N_s) for t in thrusters
    )


def initial_actuators(thrusters: Sequence[Thruster], batch: int | None = None) -> Actuators:
    """At rest: no thrust, each thruster at its line (an azimuth at its starting angle)."""
    n = len(thrusters)
    shape = (n,) if batch is None else (batch, n)
    angle = np.broadcast_to(np.array([t.line for t in thrusters]), shape).copy()
    return Actuators(np.zeros(shape), angle, np.zeros(shape, dtype=bool))


def settle(
    model: ThrusterModel,
    now: Actuators,
    thrust_command: ArrayLike,
    angle_command: ArrayLike,
    failed: ArrayLike,
    h: float,
) -> Actuators:
    """The actuators after h [s] of following the command (see the module's rules)."""
    broken = np.asarray(failed, dtype=bool)
    target = np.clip(np.asarray(thrust_command, dtype=float), -model.astern, model.ahead)
    target = np.where(broken, 0.0, target)
    tc = model.time_constant
    with np.errstate(divide="ignore"):
        gain = np.where(tc > 0.0, -np.expm1(-h / np.where(tc > 0.0, tc, 1.0)), 1.0)
    wanted = now.thrust + (target - now.thrust) * gain
    step = model.rate_limit * h
    thrust = now.thrust + np.clip(wanted - now.thrust, -step, step)
    thrust = np.where(broken, 0.0, thrust)
    aim = np.clip(np.asarray(angle_command, dtype=float), model.low, model.high)
    turn = model.slew * h
    angle = np.where(
        model.rotates & ~broken, now.angle + np.clip(aim - now.angle, -turn, turn), now.angle
    )
    return Actuators(thrust, angle, broken)


def generalized_force(thrusters: Sequence[Thruster], a: Actuators) -> FloatArray:
    """B(angles) T: (3,) for one vessel, (N, 3) for a batch."""
    x = np.array([t.x for t in thrusters])
    y = np.array([t.y for t in thrusters])
    c, s = np.cos(a.angle), np.sin(a.angle)
    c, s = np.where(np.abs(c) < ROUND_S, 0.0, c), np.where(np.abs(s) < ROUND_S, 0.0, s)
    fx, fy = a.thrust * c, a.thrust * s
    out: FloatArray = np.stack(
        [fx.sum(axis=-1), fy.sum(axis=-1), (x * fy - y * fx).sum(axis=-1)], axis=-1
    )
    return out
