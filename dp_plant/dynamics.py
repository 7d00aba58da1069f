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
    a numpy call per 3-vector operation (the in-process loop spent most of its step there)."""
    x, y, p = (float(v) for v in np.asarray(eta, dtype=float))
    u, v, r = (float(q) for q in np.asarray(nu, dtype=float))
    f0, f1, f2 = (float(a) + float(b) for a, b in zip(np.asarray(tau), np.asarray(d), strict=True))
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = model.M_inv.tolist()
    (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = model.D.tolist()
    cx, cy = (0.0, 0.0) if current is None else (float(current[0]), float(current[1]))

    def rates(p: float, u: float, v: float, r: float) -> tuple[float, ...]:
        c, s = math.cos(p), math.sin(p)
        ur, vr = u - (c * cx + s * cy), v - (c * cy - s * cx)  # nu_r = nu - R^T v_c
        g0 = f0 - (d00 * ur + d01 * vr + d02 * r)
        g1 = f1 - (d10 * ur + d11 * vr + d12 * r)
        g2 = f2 - (d20 * ur + d21 * vr + d22 * r)
        return (
            c * u - s * v,
            s * u + c * v,
            r,
            m00 * g0 + m01 * g1 + m02 * g2,
            m10 * g0 + m11 * g1 + m12 * g2,
            m20 * g0 + m21 * g1 + m22 * g2,
        )

    h = dt / substeps
    for _ in range(substeps):
        k1 = rates(p, u, v, r)
        a = 0.5 * h
        k2 = rates(p + a * k1[2], u + a * k1[3], v + a * k1[4], r + a * k1[5])
        k3 = rates(p + a * k2[2], u + a * k2[3], v + a * k2[4], r + a * k2[5])
        k4 = rates(p + h * k3[2], u + h * k3[3], v + h * k3[4], r + h * k3[5])
        w = h / 6.0
        x += w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        y += w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        p += w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        u += w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        v += w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        r += w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
    return np.array([x, y, p]), np.array([u, v, r])
