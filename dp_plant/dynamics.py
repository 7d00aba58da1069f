"""3-DOF low-speed vessel dynamics, eq (1)-(2): eta_dot = R(psi) nu, M nu_dot = tau - D nu + d.

eta = [x, y, psi] in world_ned [m, m, rad]; nu = [u, v, r] in base_link_frd [m/s, m/s, rad/s];
tau = B u is the generalized thrust force [N, N, N m] and d the disturbance, both in body frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.frames import heading, mv, planar, rotate, rotate_t
from dp_common.vessel import VesselModel


def derivatives(
    eta: FloatArray,
    nu: FloatArray,
    tau: FloatArray,
    d: FloatArray,
    model: VesselModel,
    current: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Right-hand side of eq (1)-(2). Returns (eta_dot, nu_dot), each shape (..., 3).

    current: earth-fixed current [m/s north, m/s east]; the damping then acts on the relative
    velocity nu_r = nu - R^T v_c (Fossen 2021, ch. 10), so a free hull drifts with the water.
    """
    psi = heading(eta)
    eta_dot = rotate(psi, nu)
    nu_r = nu if current is None else nu - rotate_t(psi, planar(current))
    nu_dot = mv(model.M_inv, tau - mv(model.D, nu_r) + d)
    return eta_dot, nu_dot


def rk4_step(
    eta: ArrayLike,
    nu: ArrayLike,
    tau: ArrayLike,
    d: ArrayLike,
    model: VesselModel,
    dt: float,
    substeps: int = 1,
    current: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Integrate eq (1)-(2) over dt [s] with tau, d and the current held; classic RK4 sub-steps.

    Returns new (eta, nu); the inputs are not modified. Heading is left unwrapped (continuous).
    """
    e = np.array(eta, dtype=float)
    n = np.array(nu, dtype=float)
    t = np.asarray(tau, dtype=float)
    w = np.asarray(d, dtype=float)
    h = dt / substeps
    for _ in range(substeps):
        k1e, k1n = derivatives(e, n, t, w, model, current)
        k2e, k2n = derivatives(e + 0.5 * h * k1e, n + 0.5 * h * k1n, t, w, model, current)
        k3e, k3n = derivatives(e + 0.5 * h * k2e, n + 0.5 * h * k2n, t, w, model, current)
        k4e, k4n = derivatives(e + h * k3e, n + h * k3n, t, w, model, current)
        e = e + (h / 6.0) * (k1e + 2.0 * k2e + 2.0 * k3e + k4e)
        n = n + (h / 6.0) * (k1n + 2.0 * k2n + 2.0 * k3n + k4n)
    return e, n
