"""State estimation with wave filtering: eta_hat, nu_hat from position and heading measurements.

The nonlinear passive observer of Fossen & Strand (1999), Fossen 2021 sec. 13.4, in 3 DOF:

    xi_dot   = A_w xi + K1 y~                     (wave-frequency model, eta_w_hat = C_w xi)
    eta_dot  = R(psi_hat) nu_hat + K2 y~
    b_dot    = -T^-1 b + K3 y~                    (earth-fixed bias)
    M nu_dot = -D nu_hat + R^T b + tau + R^T K4 y~ [+ K5 (nu_m - nu_hat), with a velocity sensor]
    y~ = y - eta_hat - C_w xi                     (heading wrapped)

A_w = [[0, I], [-Omega^2, -2 Lambda Omega]], C_w = [0, I]: per DOF a second-order wave model at
the wave frequency w0 = 2 pi / T0 with damping lambda. Gains (Fossen & Strand 1999): K1 = [-2
(zeta_n - lambda) w_c / w0; 2 w0 (zeta_n - lambda)], K2 = w_c, which makes the path y -> eta_hat
a notch at w0 (depth lambda / zeta_n) in series with a low pass at w_c = cutoff_ratio w0. K3
and K4 place the poles of the low-frequency error dynamics (psi fixed, T -> inf): with K2 = w_c
the characteristic polynomial m s^3 + (d + m w_c) s^2 + (d w_c + K4) s + K3 is made m (s + p)
(s + w_o)^2, a double pole at the bandwidth w_o and p = w_c + d/m - 2 w_o (must be > 0):
K4 = m (2 p w_o + w_o^2) - d w_c, K3 = m p w_o^2 (m, d: the model's diagonal). That satisfies
1/T << K3/K4 < w0 < w_c, the passivity condition. Without wave filtering the xi states and K1
are dropped; the rest is the same observer (so the two differ by the notch only).

Discrete time: at sample k the state is integrated over [t_k-1, t_k] with RK4, the thrust of that
period held, and the innovation of the measurement of k-1 (if there was one) injected with
weight `every` (the plant samples per sensor sample), so that the average gain is the
continuous one whatever the sensor rate. The estimate of k therefore uses measurements up to
k-1; a sample without a fix is dead reckoning on the model. `passthrough` (ideal sensors): the
estimate is the measurement, bit for bit.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dp_common.arrays import FloatArray, float_rows
from dp_common.frames import heading, mv, rotate, rotate_t, wrap_angles
from dp_common.validation import vector
from dp_common.vessel import VesselModel

KINDS = ("passive", "passthrough")


@dataclass(frozen=True, eq=False)
class EstimatorConfig:
    """kind: passthrough (the measurement is the estimate: ideal sensors) or passive.

    wave_period: T0 [s] of the wave model (model scale); wave_damping lambda; notch_damping
    zeta_n (> lambda); cutoff_ratio w_c / w0 (> 1); bandwidth w_o [rad/s] of the
    low-frequency error; bias_T [s]; velocity_gain K5 / M [1/s] per DOF for a velocity
    sensor; every: plant samples per sensor sample; substeps: RK4 steps per period."""

    model: VesselModel = field(default_factory=VesselModel)
    kind: str = "passthrough"
    wave_filter: bool = True
    wave_period: float = 1.0
    wave_damping: float = 0.1
    notch_damping: float = 1.0
    cutoff_ratio: float = 1.2
    bandwidth: float = 0.2
    bias_T: float = 1000.0
    velocity_gain: FloatArray = field(default_factory=lambda: np.full(3, 2.0))
    every: int = 1
    substeps: int = 2

    K11: FloatArray = field(init=False, repr=False)
    K12: FloatArray = field(init=False, repr=False)
    K2: FloatArray = field(init=False, repr=False)
    K3: FloatArray = field(init=False, repr=False)
    K4: FloatArray = field(init=False, repr=False)
    K5: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"estimator.kind must be one of {list(KINDS)}, got {self.kind!r}")
        checks = (
            ("wave_period_s", self.wave_period, "> 0", self.wave_period > 0.0),
            ("wave_damping", self.wave_damping, ">= 0", self.wave_damping >= 0.0),
            (
                "notch_damping",
                self.notch_damping,
                f"> wave_damping {self.wave_damping:g}",
                self.notch_damping > self.wave_damping,
            ),
            ("cutoff_ratio", self.cutoff_ratio, "> 1", self.cutoff_ratio > 1.0),
            ("bandwidth_rad_s", self.bandwidth, "> 0", self.bandwidth > 0.0),
            ("bias_time_constant_s", self.bias_T, "> 0", self.bias_T > 0.0),
        )
        for name, value, rule, ok in checks:
            if not (ok and math.isfinite(value)):
                raise ValueError(f"estimator.{name} must be {rule}, got {value!r}")
        object.__setattr__(
            self, "velocity_gain", vector("estimator.velocity_gain", self.velocity_gain, 3)
        )
        w0 = 2.0 * math.pi / self.wave_period
        wc = self.cutoff_ratio * w0
        m, d = np.diag(self.model.M), np.diag(self.model.D)
        p = wc + d / m - 2.0 * self.bandwidth
        if np.any(p <= 0.0):
            raise ValueError(
                f"estimator.bandwidth_rad_s {self.bandwidth:g} too high for the cut-off "
                f"{wc:.3g} rad/s: need bandwidth < (w_c + d/m) / 2"
            )
        gap = self.notch_damping - self.wave_damping
        set_ = object.__setattr__
        set_(self, "K11", np.full(3, -2.0 * gap * wc / w0))
        set_(self, "K12", np.full(3, 2.0 * w0 * gap))
        set_(self, "K2", np.full(3, wc))
        set_(self, "K4", m * (2.0 * p * self.bandwidth + self.bandwidth**2) - d * wc)
        set_(self, "K3", m * p * self.bandwidth**2)
        set_(self, "K5", m * self.velocity_gain)

    @property
    def omega0(self) -> float:
        return 2.0 * math.pi / self.wave_period


@dataclass(frozen=True, eq=False)
class EstimatorState:
    """x = [xi1 (3), xi2 (3), eta_hat (3), b_hat (3), nu_hat (3)], shape (..., 15); the
    measurement of the last sample (y, nu_m), each None without one, injected over the next
    period; fix: for a batch, the members that had one (None: all)."""

    x: FloatArray
    y: FloatArray | None
    nu_m: FloatArray | None
    fix: NDArray[np.bool_] | None = None


def initial_state(
    cfg: EstimatorConfig, y: ArrayLike, nu_m: ArrayLike | None = None
) -> EstimatorState:
    """Start at the first fix: eta_hat = y, nu_hat = the measured velocity or 0 (one vessel:
    y (3,); a batch: (N, 3))."""
    first = np.asarray(y, dtype=float)
    if first.ndim == 1:
        first = vector("first position fix", y, 3)
    x = np.zeros((*first.shape[:-1], 15))
    x[..., 6:9] = first
    if nu_m is not None:
        v = np.asarray(nu_m, dtype=float)
        x[..., 12:15] = vector("first velocity measurement", v, 3) if v.ndim == 1 else v
    return EstimatorState(x, x[..., 6:9].copy(), None if nu_m is None else x[..., 12:15].copy())


def derivative(
    cfg: EstimatorConfig,
    x: FloatArray,
    tau: FloatArray,
    y: FloatArray | None,
    nu_m: FloatArray | None,
    weight: float,
    fix: NDArray[np.bool_] | None = None,
) -> FloatArray:
    """The observer's right-hand side with the measurement y (None: no injection; fix: the
    batch members that have one)."""
    xi1, xi2, eta, b, nu = x[..., 0:3], x[..., 3:6], x[..., 6:9], x[..., 9:12], x[..., 12:15]
    w0, lam = cfg.omega0, cfg.wave_damping
    if y is None:
        e = np.zeros_like(eta)
    else:
        e = y - eta - xi2 if cfg.wave_filter else y - eta
        e[..., 2] = wrap_angles(e[..., 2])
        e = weight * e
        if fix is not None:
            e = np.where(fix, e, 0.0)
    psi = heading(eta)
    if cfg.wave_filter:
        d_xi1 = xi2 + cfg.K11 * e
        d_xi2 = -(w0**2) * xi1 - 2.0 * lam * w0 * xi2 + cfg.K12 * e
    else:
        d_xi1 = d_xi2 = np.zeros_like(eta)
    force = -mv(cfg.model.D, nu) + rotate_t(psi, b + cfg.K4 * e) + tau
    if nu_m is not None:
        correction = weight * cfg.K5 * (nu_m - nu)
        force = force + (correction if fix is None else np.where(fix, correction, 0.0))
    return np.concatenate(
        [
            d_xi1,
            d_xi2,
            rotate(psi, nu) + cfg.K2 * e,
            -b / cfg.bias_T + cfg.K3 * e,
            mv(cfg.model.M_inv, force),
        ],
        axis=-1,
    )


def step(
    cfg: EstimatorConfig,
    state: EstimatorState,
    tau: ArrayLike,
    dt: float,
    y: FloatArray | None,
    nu_m: FloatArray | None = None,
    fix: NDArray[np.bool_] | None = None,
) -> EstimatorState:
    """Advance over one period [t_k-1, t_k] with the thrust tau of that period; y, nu_m: the
    measurement of sample k (None: none; fix: the batch members that have one), kept for the
    next period."""
    t = np.asarray(tau, dtype=float)
    x = state.x
    h = dt / cfg.substeps
    weight = float(cfg.every)
    y0, v0, f0 = state.y, state.nu_m, state.fix
    if x.ndim == 1 and t.ndim == 1 and f0 is None:
        return EstimatorState(_step_one(cfg, x, t, h, weight, y0, v0), y, nu_m, fix)
    for _ in range(cfg.substeps):
        k1 = derivative(cfg, x, t, y0, v0, weight, f0)
        k2 = derivative(cfg, x + 0.5 * h * k1, t, y0, v0, weight, f0)
        k3 = derivative(cfg, x + 0.5 * h * k2, t, y0, v0, weight, f0)
        k4 = derivative(cfg, x + h * k3, t, y0, v0, weight, f0)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return EstimatorState(x, y, nu_m, fix)


class _One(NamedTuple):
    """What one vessel's estimator step holds fixed over a period, as floats."""

    gains: tuple[tuple[float, ...], ...]  # K11, K12, K2, K3, K4, K5
    D: tuple[tuple[float, ...], ...]
    M_inv: tuple[tuple[float, ...], ...]
    w2: float  # omega0^2
    lw: float  # 2 lambda omega0
    bias_T: float
    filtered: bool
    tau: tuple[float, ...]
    y: tuple[float, ...] | None  # the fix injected over the period (None: none)
    nu_m: tuple[float, ...] | None  # the velocity measurement
    weight: float


@functools.lru_cache(maxsize=64)
def _floats(cfg: EstimatorConfig) -> tuple[tuple[tuple[float, ...], ...], ...]:
    """One vessel's gains K11, K12, K2, K3, K4, K5 and the rows of D and M^-1 as floats."""
    gains = (cfg.K11, cfg.K12, cfg.K2, cfg.K3, cfg.K4, cfg.K5)
    as_rows = tuple(tuple(float(g) for g in np.broadcast_to(k, 3)) for k in gains)
    D, M_inv = float_rows(cfg.model.D), float_rows(cfg.model.M_inv)
    return as_rows, D, M_inv


def _one_rates(c: _One, x: list[float]) -> list[float]:
    """`derivative` of one vessel in floats, its operations in the same order."""
    a0, a1, a2, b0, b1, b2, p0, p1, p2, h0, h1, h2, u, v, r = x  # xi1 xi2 eta b_hat nu
    k11, k12, k2, k3, k4, k5 = c.gains
    e0 = e1 = e2 = 0.0
    if c.y is not None:
        y0, y1, y2 = c.y
        e0, e1, e2 = (
            (y0 - p0 - b0, y1 - p1 - b1, y2 - p2 - b2)
            if c.filtered
            else (y0 - p0, y1 - p1, y2 - p2)
        )
        e2 = (e2 + math.pi) % (2.0 * math.pi) - math.pi
        e0, e1, e2 = c.weight * e0, c.weight * e1, c.weight * e2
    cs, sn = math.cos(p2), math.sin(p2)
    dx1 = dx2 = (0.0, 0.0, 0.0)
    if c.filtered:
        dx1 = (b0 + k11[0] * e0, b1 + k11[1] * e1, b2 + k11[2] * e2)
        dx2 = (
            -c.w2 * a0 - c.lw * b0 + k12[0] * e0,
            -c.w2 * a1 - c.lw * b1 + k12[1] * e1,
            -c.w2 * a2 - c.lw * b2 + k12[2] * e2,
        )
    g0, g1, g2 = h0 + k4[0] * e0, h1 + k4[1] * e1, h2 + k4[2] * e2
    (D0, D1, D2), (M0, M1, M2), (f0, f1, f2) = c.D, c.M_inv, c.tau
    q0 = -(D0[0] * u + D0[1] * v + D0[2] * r) + (cs * g0 + sn * g1) + f0  # + R^T g + tau
    q1 = -(D1[0] * u + D1[1] * v + D1[2] * r) + (cs * g1 - sn * g0) + f1
    q2 = -(D2[0] * u + D2[1] * v + D2[2] * r) + g2 + f2
    if c.nu_m is not None:
        m0, m1, m2 = c.nu_m
        q0 = q0 + c.weight * k5[0] * (m0 - u)
        q1 = q1 + c.weight * k5[1] * (m1 - v)
        q2 = q2 + c.weight * k5[2] * (m2 - r)
    return [
        *dx1,
        *dx2,
        cs * u - sn * v + k2[0] * e0,
        sn * u + cs * v + k2[1] * e1,
        r + k2[2] * e2,
        -h0 / c.bias_T + k3[0] * e0,
        -h1 / c.bias_T + k3[1] * e1,
        -h2 / c.bias_T + k3[2] * e2,
        M0[0] * q0 + M0[1] * q1 + M0[2] * q2,
        M1[0] * q0 + M1[1] * q1 + M1[2] * q2,
        M2[0] * q0 + M2[1] * q1 + M2[2] * q2,
    ]


def _step_one(
    cfg: EstimatorConfig,
    x0: FloatArray,
    tau: FloatArray,
    h: float,
    weight: float,
    y: FloatArray | None,
    nu_m: FloatArray | None,
) -> FloatArray:
    """step's RK4 for one vessel in float arithmetic: `derivative`'s operations in the same
    order, without a numpy call per 3-vector operation (the estimator was a third of the
    in-process loop's step in a sea); equal to the batch path but for the rounding of the
    matrix products' summation order."""
    gains, D, M_inv = _floats(cfg)
    c = _One(
        gains, D, M_inv, cfg.omega0**2, 2.0 * cfg.wave_damping * cfg.omega0, cfg.bias_T,
        cfg.wave_filter, tuple(tau.tolist()), None if y is None else tuple(np.asarray(y).tolist()),
        None if nu_m is None else tuple(np.asarray(nu_m).tolist()), weight,
    )  # fmt: skip
    x = x0.tolist()
    half, h6 = 0.5 * h, h / 6.0
    for _ in range(cfg.substeps):
        r1 = _one_rates(c, x)
        r2 = _one_rates(c, [xi + half * ki for xi, ki in zip(x, r1)])  # noqa: B905 (15 each)
        r3 = _one_rates(c, [xi + half * ki for xi, ki in zip(x, r2)])  # noqa: B905
        r4 = _one_rates(c, [xi + h * ki for xi, ki in zip(x, r3)])  # noqa: B905
        x = [
            xi + h6 * (p + 2.0 * q + 2.0 * r + w)
            for xi, p, q, r, w in zip(x, r1, r2, r3, r4)  # noqa: B905
        ]
    return np.array(x)


def estimate(state: EstimatorState) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(eta_hat, nu_hat, the wave-frequency motion estimate eta_w_hat)."""
    x = state.x
    return x[..., 6:9].copy(), x[..., 12:15].copy(), x[..., 3:6].copy()


def linear_error_matrix(cfg: EstimatorConfig, eps: float = 1e-7) -> FloatArray:
    """A of the observer linearised at rest, psi = 0, no velocity sensor: x_dot = A x + B y."""
    n = 15
    zero, base = np.zeros(3), derivative(cfg, np.zeros(n), np.zeros(3), np.zeros(3), None, 1.0)
    A = np.zeros((n, n))
    for j in range(n):
        x = np.zeros(n)
        x[j] = eps
        A[:, j] = (derivative(cfg, x, zero, zero, None, 1.0) - base) / eps
    return A


def transfer(cfg: EstimatorConfig, omega: float) -> FloatArray:
    """|eta_hat / y| per DOF at frequency omega [rad/s] of the linearised observer (psi = 0):
    the closed-form frequency response the tests compare the discrete observer against."""
    A = linear_error_matrix(cfg)
    Bm = np.zeros((15, 3))
    for i in range(3):
        unit = np.zeros(3)
        unit[i] = 1.0
        Bm[:, i] = derivative(cfg, np.zeros(15), np.zeros(3), unit, None, 1.0)
    H = np.linalg.solve(1j * omega * np.eye(15) - A, Bm)
    return np.asarray(np.abs(np.diag(H[6:9, :])))
