"""3-DOF low-speed vessel model, eq (1)-(6): eta_dot = R(psi) nu, M nu_dot = tau - D nu + d.

eta = [x, y, psi] in world_ned [m, m, rad]; nu = [u, v, r] in base_link_frd [m/s, m/s, rad/s];
tau = B u is the generalized thrust force [N, N, N m] and d the disturbance, both in body frame.
The paper's D(v) = -diag(d11, d22, d33) holds the (negative) hydrodynamic derivatives; here D
is the positive damping matrix, so the damping force is -D nu, as in eq (2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from dp_hil.frames import FloatArray, rotation
from dp_hil.validation import (
    matrix3,
    require_positive_definite,
    require_positive_semidefinite,
)

# Paper, CyberShip II: M = diag(m11, m22, m33), D = diag(d11, d22, d33) (eq 5-6).
CS2_M_DIAG = (25.8, 33.8, 2.76)
CS2_D_DIAG = (2.0, 7.0, 0.5)
# Fossen's MSS initCS2.m full linear DP model: a "true" plant under the diagonal nominal model.
CS2_M_FULL = ((25.8, 0.0, 0.0), (0.0, 33.8, 1.0115), (0.0, 1.0115, 2.76))
CS2_D_FULL = ((2.0, 0.0, 0.0), (0.0, 7.0, 0.1), (0.0, 0.1, 0.5))


@dataclass(frozen=True, eq=False)
class VesselModel:
    """Rigid-body + added mass M (symmetric positive definite) and linear damping D, both 3x3.

    Accepts 3 diagonal entries, 9 row-major entries or a 3x3 matrix for each.
    """

    M: FloatArray = field(default_factory=lambda: np.diag(CS2_M_DIAG))
    D: FloatArray = field(default_factory=lambda: np.diag(CS2_D_DIAG))
    M_inv: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = matrix3("M", self.M)
        d = matrix3("D", self.D)
        require_positive_definite("M", m)
        require_positive_semidefinite("D", d)
        object.__setattr__(self, "M", m)
        object.__setattr__(self, "D", d)
        object.__setattr__(self, "M_inv", np.linalg.inv(m))


def derivatives(
    eta: FloatArray, nu: FloatArray, tau: FloatArray, d: FloatArray, model: VesselModel
) -> tuple[FloatArray, FloatArray]:
    """Right-hand side of eq (1)-(2). Returns (eta_dot, nu_dot), each shape (3,)."""
    eta_dot = rotation(float(eta[2])) @ nu
    nu_dot = model.M_inv @ (tau - model.D @ nu + d)
    return eta_dot, nu_dot


def rk4_step(
    eta: ArrayLike,
    nu: ArrayLike,
    tau: ArrayLike,
    d: ArrayLike,
    model: VesselModel,
    dt: float,
    substeps: int = 1,
) -> tuple[FloatArray, FloatArray]:
    """Integrate eq (1)-(2) over dt [s] with tau and d held constant; classic RK4 sub-steps.

    Returns new (eta, nu); the inputs are not modified. Heading is left unwrapped (continuous).
    """
    e = np.array(eta, dtype=float)
    n = np.array(nu, dtype=float)
    t = np.asarray(tau, dtype=float)
    w = np.asarray(d, dtype=float)
    h = dt / substeps
    for _ in range(substeps):
        k1e, k1n = derivatives(e, n, t, w, model)
        k2e, k2n = derivatives(e + 0.5 * h * k1e, n + 0.5 * h * k1n, t, w, model)
        k3e, k3n = derivatives(e + 0.5 * h * k2e, n + 0.5 * h * k2n, t, w, model)
        k4e, k4n = derivatives(e + h * k3e, n + h * k3n, t, w, model)
        e = e + (h / 6.0) * (k1e + 2.0 * k2e + 2.0 * k3e + k4e)
        n = n + (h / 6.0) * (k1n + 2.0 * k2n + 2.0 * k3n + k4n)
    return e, n
