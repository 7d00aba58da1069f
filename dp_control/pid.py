"""Nonlinear PID DP law, the classic baseline (Fossen 2021, ch. 12; MSS's DP examples).

Errors are taken in the earth frame and rotated into the body frame, so the law holds for any
heading: with e = eta - eta_d (heading wrapped) and z = integral of e,
    tau = -R(psi)^T (Kp e + Ki z) - Kd (nu - R^T eta_d_dot) + M R^T eta_d_ddot.
No disturbance estimate is used: the integral action removes a steady offset (run it with
`observer: none`, or the estimate is simply not used).

Tuning (documented method): pole placement per DOF on the diagonal of the model. For
m x'' + d x' = tau the closed loop m s^3 + (d + kd) s^2 + kp s + ki = m (s + omega)^3 (a triple
pole at -omega) gives kp = 3 m omega^2, kd = 3 m omega - d, ki = m omega^3. omega is the
closed-loop bandwidth per DOF [rad/s]; it must exceed d / (3 m), else kd < 0.

Anti-windup against the thrust limits: the integral is clamped so that |ki z| <= integral_limit
per DOF [N, N, N m] (default unlimited); set it to what the thrusters can give, so the integral
never asks for more than the box holds and recovers at once when the error changes sign.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.frames import heading, mv, pose_error, rotate_t
from dp_common.validation import vector
from dp_common.vessel import VesselModel


@dataclass(frozen=True, eq=False)
class PidConfig:
    """Bandwidth omega per DOF [rad/s], integral limit per DOF [N, N, N m], the model."""

    omega: FloatArray = field(default_factory=lambda: np.array([0.2, 0.2, 0.3]))
    integral_limit: FloatArray = field(default_factory=lambda: np.full(3, math.inf))
    model: VesselModel = field(default_factory=VesselModel)
    Kp: FloatArray = field(init=False, repr=False)
    Kd: FloatArray = field(init=False, repr=False)
    Ki: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        w = vector("pid.omega", self.omega, 3)
        if not np.all(w > 0.0):
            raise ValueError(f"pid.omega must be > 0 per DOF, got {w.tolist()}")
        limit = vector("pid.integral_limit_N", self.integral_limit, 3, finite=False)
        if not np.all(limit > 0.0):
            raise ValueError(f"pid.integral_limit_N must be > 0 per DOF, got {limit.tolist()}")
        m, d = np.diag(self.model.M), np.diag(self.model.D)
        kd = 3.0 * m * w - d
        if not np.all(kd >= 0.0):
            raise ValueError(
                f"pid.omega must be >= d / (3 m) = {np.round(d / (3 * m), 4).tolist()} per DOF "
                f"(else the derivative gain is negative), got {w.tolist()}"
            )
        for name, value in (
            ("omega", w),
            ("integral_limit", limit),
            ("Kp", 3.0 * m * w**2),
            ("Kd", kd),
            ("Ki", m * w**3),
        ):
            object.__setattr__(self, name, value)

    def force(
        self,
        memory: Any,
        dt: float | None,
        eta: ArrayLike,
        nu: ArrayLike,
        d_hat: ArrayLike,
        eta_d: ArrayLike,
        eta_d_dot: ArrayLike,
        eta_d_ddot: ArrayLike,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The `ControlLaw` protocol: (tau, nu - R^T eta_d_dot, the integral z for the next
        sample). memory: the integral of e so far (None at the first sample); dt [s]."""
        e_arr = np.asarray(eta, float)
        e = pose_error(e_arr, eta_d)
        z = np.zeros_like(e) if memory is None else np.asarray(memory, float)
        if dt is not None and dt > 0.0:
            z = z + e * dt
        cap = self.integral_limit / self.Ki
        z = np.clip(z, -cap, cap)
        psi = heading(e_arr)
        velocity_error = np.asarray(nu, float) - rotate_t(psi, np.asarray(eta_d_dot, float))
        tau = (
            -rotate_t(psi, self.Kp * e + self.Ki * z)
            - self.Kd * velocity_error
            + mv(self.model.M, rotate_t(psi, np.asarray(eta_d_ddot, float)))
        )
        return np.asarray(tau), np.asarray(velocity_error), z
