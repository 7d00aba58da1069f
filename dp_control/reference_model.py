"""DP reference model (beyond the paper; Fossen's third-order setpoint filter).

eta_d''' + (2 zeta + 1) omega eta_d'' + (2 zeta + 1) omega^2 eta_d' + omega^3 eta_d = omega^3 r,
per DOF, with the velocity and acceleration of the reference clamped to v_max, a_max, so the
reference moves at a pace the thrusters can follow. The heading error r - eta_d is wrapped.
Integrated with explicit Euler sub-steps of at most max_step_s (default 10 ms; the filter poles
are at omega <= a few rad/s, far inside Euler's stability region), so the reference path does
not depend on the node's sample time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.frames import wrap_angles
from dp_common.validation import vector


@dataclass(frozen=True, eq=False)
class ReferenceModelConfig:
    """omega [rad/s], zeta [-], v_max [m/s, m/s, rad/s], a_max [m/s^2, m/s^2, rad/s^2], per DOF."""

    omega: FloatArray = field(default_factory=lambda: np.array([0.2, 0.2, 0.3]))
    zeta: FloatArray = field(default_factory=lambda: np.array([1.0, 1.0, 1.0]))
    v_max: FloatArray = field(default_factory=lambda: np.array([0.2, 0.2, math.radians(10)]))
    a_max: FloatArray = field(default_factory=lambda: np.array([0.05, 0.05, math.radians(5)]))
    max_step_s: float = 0.01  # longest Euler sub-step [s]; at most 1 s (1 / omega ~ 3 s)

    def __post_init__(self) -> None:
        if not (isinstance(self.max_step_s, int | float) and 0.0 < self.max_step_s <= 1.0):
            raise ValueError(
                f"reference_model.max_step_s must be in (0, 1] s, got {self.max_step_s!r}"
            )
        for name in ("omega", "zeta", "v_max", "a_max"):
            v = vector(f"reference_model.{name}", getattr(self, name), 3)
            if not np.all(v > 0.0):
                raise ValueError(f"reference_model.{name} must be > 0 per DOF, got {v.tolist()}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True, eq=False)
class ReferenceState:
    """eta_d, eta_d_dot, eta_d_ddot in world_ned, each (3,)."""

    eta_d: FloatArray
    eta_d_dot: FloatArray
    eta_d_ddot: FloatArray


def initial_reference(eta0: ArrayLike) -> ReferenceState:
    """At rest at the vessel's pose: the reference then glides to the setpoint."""
    return ReferenceState(np.array(eta0, dtype=float), np.zeros(3), np.zeros(3))


def reference_step(
    cfg: ReferenceModelConfig, state: ReferenceState, target: ArrayLike, dt: float
) -> ReferenceState:
    """Advance the filter by dt [s] towards target r = [x, y, psi]."""
    r = np.asarray(target, float)
    x, v, a = state.eta_d.copy(), state.eta_d_dot.copy(), state.eta_d_ddot.copy()
    w, k = cfg.omega, 2.0 * cfg.zeta + 1.0
    n = max(1, math.ceil(dt / cfg.max_step_s - 1e-9))
    h = dt / n
    for _ in range(n):
        err = r - x
        err[..., 2] = wrap_angles(err[..., 2])
        jerk = w**3 * err - k * w**2 * v - k * w * a
        a = np.clip(a + h * jerk, -cfg.a_max, cfg.a_max)
        v = np.clip(v + h * a, -cfg.v_max, cfg.v_max)
        x = x + h * v
    return ReferenceState(x, v, a)
