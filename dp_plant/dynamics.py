"""3-DOF low-speed vessel dynamics, eq (1)-(2): eta_dot = R(psi) nu, M nu_dot = tau - D nu + d.

eta = [x, y, psi] in world_ned [m, m, rad]; nu = [u, v, r] in base_link_frd [m/s, m/s, rad/s];
tau = B u is the generalized thrust force [N, N, N m] and d the disturbance, both in body frame.
"""

from __future__ import annotations

import math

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
    if np.ndim(eta) == 1 and (current is None or np.ndim(current) == 1):
        return _rk4_one(eta, nu, tau, d, model, dt, substeps, current)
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


def _rk4_one(
    eta: ArrayLike,
    nu: ArrayLike,
    tau: ArrayLike,
    d: ArrayLike,
    model: VesselModel,
    dt: float,
    substeps: int,
    current: FloatArray | None,
) -> tuple[FloatArray, FloatArray]:
    """rk4_step for one vessel in float arithmetic: the same stages as the batch path, without
    a numpy call per 3-vector operation (the in-process loop spent most of its step there).
    Each stage's rates are added into the sum k1 + 2 k2 + 2 k3 + k4 as they come (the batch
    path's order) and give the next stage's point."""
    x, y, p = np.asarray(eta, dtype=float).tolist()
    u, v, r = np.asarray(nu, dtype=float).tolist()
    f0, f1, f2 = (
        a + b
        for a, b in zip(np.asarray(tau, float).tolist(), np.asarray(d, float).tolist(), strict=True)
    )
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = model.M_inv.tolist()
    (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = model.D.tolist()
    cx, cy = (0.0, 0.0) if current is None else (float(current[0]), float(current[1]))
    h = dt / substeps
    # (weight of the stage in the sum, step from the start to the next stage's point)
    stages = ((1.0, 0.5 * h), (2.0, 0.5 * h), (2.0, h), (1.0, 0.0))
    for _ in range(substeps):
        ps, us, vs, rs = p, u, v, r  # the stage's point (heading and velocities)
        sx = sy = sp = su = sv = sr = 0.0
        for weight, ahead in stages:
            c, s = math.cos(ps), math.sin(ps)
            ur, vr = us - (c * cx + s * cy), vs - (c * cy - s * cx)  # nu_r = nu - R^T v_c
            g0 = f0 - (d00 * ur + d01 * vr + d02 * rs)
            g1 = f1 - (d10 * ur + d11 * vr + d12 * rs)
            g2 = f2 - (d20 * ur + d21 * vr + d22 * rs)
            du = m00 * g0 + m01 * g1 + m02 * g2  # M^-1 (tau - D nu_r + d)
            dv = m10 * g0 + m11 * g1 + m12 * g2
            dr = m20 * g0 + m21 * g1 + m22 * g2
            sx += weight * (c * us - s * vs)  # R(psi) nu
            sy += weight * (s * us + c * vs)
            sp += weight * rs
            su += weight * du
            sv += weight * dv
            sr += weight * dr
            ps, us, vs, rs = p + ahead * rs, u + ahead * du, v + ahead * dv, r + ahead * dr
        w = h / 6.0
        x += w * sx
        y += w * sy
        p += w * sp
        u += w * su
        v += w * sv
        r += w * sr
    return np.array([x, y, p]), np.array([u, v, r])
