"""Backstepping DP law of eq (12)-(15) with the disturbance estimate from the observer.

z1 = eta - eta_d (heading wrapped), phi = R^T(psi) (eta_d_dot - K1 z1), z2 = nu - phi,
tau = -K2 z2 + D nu - d_hat + M phi_dot (eq 15, the generalized force B tau_c).
For a fixed setpoint (eta_d_dot = 0, the paper's case) phi is eq (13), -R^T K1 z1; with a moving
reference (the reference model) the feed-forward R^T eta_d_dot keeps z1_dot = -K1 z1 + R z2.
phi_dot is analytic: d/dt R^T = r S^T R^T, z1_dot = R nu - eta_d_dot.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray, Rows, float_rows, rows_times
from dp_common.frames import heading, mv, pose_error, rotate, rotate_t, skew_t
from dp_common.similarity import damping_bound, rate_bound, said
from dp_common.validation import (
    matrix3,
    min_eigenvalue,
    require_diagonal,
    require_min_eigenvalue,
    require_positive_definite,
)
from dp_common.vessel import VesselModel


@dataclass(frozen=True, eq=False)
class BacksteppingConfig:
    """Gains K1 (positive definite diagonal) and K2 (symmetric positive definite), 3x3 each.

    Validated against the closed-loop bound of eq (18)-(19): K1 > I/2 and K2 > I, in the
    paper's units (for another vessel Froude-scaled from the paper's model: reference_scale).
    """

    K1: FloatArray = field(default_factory=lambda: np.diag([2.0, 2.0, 2.0]))
    K2: FloatArray = field(default_factory=lambda: np.diag([7.0, 7.0, 7.0]))
    model: VesselModel = field(default_factory=VesselModel)
    reference_scale: float = 1.0  # the vessel against the paper's model (dp_common.similarity)

    def __post_init__(self) -> None:
        k1 = matrix3("K1", self.K1)
        k2 = matrix3("K2", self.K2)
        require_diagonal("K1", k1)
        require_positive_definite("K1", k1)
        require_positive_definite("K2", k2)
        r = self.reference_scale
        require_min_eigenvalue(
            "K1",
            k1,
            0.5 * rate_bound(r),
            "the closed-loop condition K1 > I/2 of eq 18-19" + said(r),
        )
        require_min_eigenvalue(
            "K2", k2, damping_bound(r), "the closed-loop condition K2 > I of eq 18-19" + said(r)
        )
        object.__setattr__(self, "K1", k1)
        object.__setattr__(self, "K2", k2)

    def force(
        self,
        memory: None,
        dt: float | None,
        eta: ArrayLike,
        nu: ArrayLike,
        d_hat: ArrayLike,
        eta_d: ArrayLike,
        eta_d_dot: ArrayLike,
        eta_d_ddot: ArrayLike,
    ) -> tuple[FloatArray, FloatArray, None]:
        """The `ControlLaw` protocol: (tau of eq 15, z2 of eq 14, no memory)."""
        tau, z2 = _law(self, (eta, nu, d_hat, eta_d, eta_d_dot, eta_d_ddot))
        return tau, z2, None


def virtual_control(
    K1: FloatArray, eta: ArrayLike, eta_d: ArrayLike, eta_d_dot: ArrayLike = (0.0, 0.0, 0.0)
) -> FloatArray:
    """Virtual control, eq (13) + feed-forward: phi = R^T (eta_d_dot - K1 z1). Body, (..., 3)."""
    e = np.asarray(eta, float)
    v = np.asarray(eta_d_dot, float) - mv(K1, pose_error(e, eta_d))
    return rotate_t(heading(e), v)


def virtual_control_rate(
    K1: FloatArray,
    eta: ArrayLike,
    nu: ArrayLike,
    eta_d: ArrayLike,
    eta_d_dot: ArrayLike = (0.0, 0.0, 0.0),
    eta_d_ddot: ArrayLike = (0.0, 0.0, 0.0),
) -> FloatArray:
    """phi_dot = r S^T R^T (eta_d_dot - K1 z1) + R^T (eta_d_ddot - K1 (R nu - eta_d_dot)).

    Body frame, shape (..., 3). With eta_d_dot = eta_d_ddot = 0 this is the derivative of eq (13).
    """
    e = np.asarray(eta, float)
    n = np.asarray(nu, float)
    ref_dot = np.asarray(eta_d_dot, float)
    psi = heading(e)
    z1 = pose_error(e, eta_d)
    z1_dot = rotate(psi, n) - ref_dot
    turning = n[..., 2:3] * skew_t(rotate_t(psi, ref_dot - mv(K1, z1)))
    return turning + rotate_t(psi, np.asarray(eta_d_ddot, float) - mv(K1, z1_dot))


def control_law(
    cfg: BacksteppingConfig,
    eta: ArrayLike,
    nu: ArrayLike,
    d_hat: ArrayLike,
    eta_d: ArrayLike,
    eta_d_dot: ArrayLike = (0.0, 0.0, 0.0),
    eta_d_ddot: ArrayLike = (0.0, 0.0, 0.0),
) -> FloatArray:
    """Eq (15) without B^-1: the generalized force demand tau [N, N, N m], shape (..., 3).

    Allocation to thrusters (B^-1, limits) is the allocator's job.
    """
    return _law(cfg, (eta, nu, d_hat, eta_d, eta_d_dot, eta_d_ddot))[0]


def _law(cfg: BacksteppingConfig, inputs: tuple[ArrayLike, ...]) -> tuple[FloatArray, FloatArray]:
    """(tau of eq 15, z2 of eq 14) of inputs (eta, nu, d_hat, eta_d, eta_d_dot, eta_d_ddot):
    z2 computed once for both."""
    if all(np.ndim(v) == 1 for v in inputs):
        return _law_one(cfg, inputs)
    eta, nu, d_hat, eta_d, eta_d_dot, eta_d_ddot = inputs
    n = np.asarray(nu, float)
    phi_dot = virtual_control_rate(cfg.K1, eta, n, eta_d, eta_d_dot, eta_d_ddot)
    z2 = velocity_error(cfg, eta, n, eta_d, eta_d_dot)
    m, d = cfg.model.M, cfg.model.D
    tau = np.asarray(-mv(cfg.K2, z2) + mv(d, n) - np.asarray(d_hat, float) + mv(m, phi_dot))
    return tau, z2


@functools.lru_cache(maxsize=64)
def _rows(cfg: BacksteppingConfig) -> tuple[Rows, ...]:
    """K1, K2, M, D of one vessel as rows of floats."""
    return tuple(float_rows(m) for m in (cfg.K1, cfg.K2, cfg.model.M, cfg.model.D))


def _law_one(
    cfg: BacksteppingConfig, inputs: tuple[ArrayLike, ...]
) -> tuple[FloatArray, FloatArray]:
    """_law for one vessel in float arithmetic: the operations of virtual_control_rate,
    velocity_error and eq (15) in their order (z1 once), without a numpy call per 3-vector."""
    (x, y, p), (u, v, r), (h0, h1, h2), (xd, yd, pd), (a0, a1, a2), (j0, j1, j2) = (
        np.asarray(w, float).tolist() for w in inputs
    )
    K1, K2, M, D = _rows(cfg)
    c, s = math.cos(p), math.sin(p)
    z0, z1, z2 = x - xd, y - yd, ((p - pd) + math.pi) % (2.0 * math.pi) - math.pi  # pose_error
    k0, k1, k2 = rows_times(K1, z0, z1, z2)
    g0, g1, g2 = a0 - k0, a1 - k1, a2 - k2  # eta_d_dot - K1 z1
    phi0, phi1, phi2 = c * g0 + s * g1, c * g1 - s * g0, g2  # R^T (...)
    w0, w1, w2 = (c * u - s * v) - a0, (s * u + c * v) - a1, r - a2  # z1_dot = R nu - eta_d_dot
    q0, q1, q2 = rows_times(K1, w0, w1, w2)
    f0, f1, f2 = j0 - q0, j1 - q1, j2 - q2
    dot0 = r * phi1 + (c * f0 + s * f1)  # r S^T R^T (...) + R^T (...)
    dot1 = r * -phi0 + (c * f1 - s * f0)
    dot2 = r * 0.0 + f2
    e0, e1, e2 = u - phi0, v - phi1, r - phi2  # z2 = nu - phi
    kz, dn, mp = rows_times(K2, e0, e1, e2), rows_times(D, u, v, r), rows_times(M, dot0, dot1, dot2)
    d_hat = (h0, h1, h2)
    tau = [-kz[i] + dn[i] - d_hat[i] + mp[i] for i in range(3)]
    return np.array(tau), np.array([e0, e1, e2])


def velocity_error(
    cfg: BacksteppingConfig,
    eta: ArrayLike,
    nu: ArrayLike,
    eta_d: ArrayLike,
    eta_d_dot: ArrayLike = (0.0, 0.0, 0.0),
) -> FloatArray:
    """z2 = nu - phi, the second backstepping error. Body frame, shape (..., 3)."""
    return np.asarray(np.asarray(nu, float) - virtual_control(cfg.K1, eta, eta_d, eta_d_dot))


def convergence_rate(K0: FloatArray, cfg: BacksteppingConfig) -> float:
    """mu of eq (19): min(lambda_min(K1 - I/2), lambda_min((K2 - I) M^-1), lambda_min(K0 - I)).

    V decays like exp(-2 mu t) to its ultimate bound (eq 20).
    """
    eye = np.eye(3)
    k2_term = np.linalg.eigvals((cfg.K2 - eye) @ cfg.model.M_inv).real.min()
    return float(min(min_eigenvalue(cfg.K1 - 0.5 * eye), k2_term, min_eigenvalue(K0 - eye)))
