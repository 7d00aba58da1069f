"""Nonlinear disturbance observer of eq (7)-(8) / (24), discretized exactly.

Continuous law: d_hat = q + K0 M nu (eq 7), q_dot = -K0 q - K0 (-D nu + tau + K0 M nu) (eq 8),
where tau is the generalized thrust: B tau_c commanded (eq 8) or B tau_p applied (eq 24). Which
one is the caller's choice; the saturated design feeds the applied force so d_hat estimates the
environment and not the saturation deficit.

Discretization (why this one): the q dynamics are linear, q_dot = -K0 (q + v) with
v = (K0 M - D) nu + tau. Over one sample T the thrust is truly constant (the plant holds it),
and nu is taken linear between its two samples nu_k, nu_k+1 (first-order hold; the observer has
nu_k+1 before it must publish d_hat_k+1). That input is integrated exactly:
    q_k+1 = Phi q_k - (I - Phi) v_k - (I - (I - Phi)(K0 T)^-1) (v_k+1 - v_k),  Phi = expm(-K0 T).
K0 is symmetric positive definite, so Phi has eigenvalues exp(-lambda_i T) in (0, 1) and the two
input gains have eigenvalues in [0, 1): stable for any sample time, unlike forward Euler, which
diverges for T > 2 / lambda_max(K0). Holding nu constant instead (zero-order hold) would leave an
O(T) error of about K0 M nu_dot T / 2 in d_hat; the first-order hold makes it O(T^2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.frames import mv
from dp_common.similarity import rate_bound, said
from dp_common.validation import matrix3, require_min_eigenvalue, require_positive_definite
from dp_common.vessel import VesselModel


@dataclass(frozen=True, eq=False)
class ObserverConfig:
    """Observer gain K0 (symmetric positive definite, 3x3) and the nominal vessel model.

    The observer converges for lambda_min(K0) > 1/2 (eq 11), in the paper's units: for another
    vessel the bound is Froude-scaled from the paper's model (reference_scale,
    dp_common.similarity). The closed-loop bound of eq (18)-(19) also needs K0 > I; set
    closed_loop_bound=False to use the observer alone (e.g. re-estimating a recorded run with
    another gain).
    """

    K0: FloatArray = field(default_factory=lambda: np.diag([5.0, 5.0, 5.0]))
    model: VesselModel = field(default_factory=VesselModel)
    closed_loop_bound: bool = True
    reference_scale: float = 1.0  # the vessel against the paper's model (dp_common.similarity)
    _eig: tuple[FloatArray, FloatArray] = field(init=False, repr=False)
    K0M: FloatArray = field(init=False, repr=False)  # K0 M of eq (7)
    K0M_minus_D: FloatArray = field(init=False, repr=False)  # K0 M - D of eq (8)
    _gains: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = field(
        init=False, repr=False
    )  # gains(dt) of each period used (a loop has one or two)

    def __post_init__(self) -> None:
        k0 = matrix3("K0", self.K0)
        require_positive_definite("K0", k0)
        r = self.reference_scale
        rate = rate_bound(r)
        require_min_eigenvalue("K0", k0, 0.5 * rate, "the observer condition of eq 11" + said(r))
        if self.closed_loop_bound:
            rule = "the closed-loop condition K0 > I of eq 18-19" + said(r)
            require_min_eigenvalue("K0", k0, rate, rule)
        object.__setattr__(self, "K0", k0)
        object.__setattr__(self, "_eig", np.linalg.eigh(k0))
        object.__setattr__(self, "K0M", k0 @ self.model.M)
        object.__setattr__(self, "K0M_minus_D", self.K0M - self.model.D)
        object.__setattr__(self, "_gains", {})

    def gains(self, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(Phi, I - Phi, I - (I - Phi)(K0 dt)^-1) of the exact update, via eigh of K0; computed
        once per period dt."""
        known = self._gains.get(dt)
        if known is None:
            if len(self._gains) > 16:  # periods that vary (a graph's measured ones)
                self._gains.clear()
            known = self._gains[dt] = self._exact_gains(dt)
        return known

    def _exact_gains(self, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        lam, vec = self._eig
        x = lam * dt
        decay = np.exp(-x)
        ramp = 1.0 - (-np.expm1(-x)) / x  # 1 - (1 - e^-x) / x, in [0, 1)

        def fn(values: FloatArray) -> FloatArray:
            out = np.asarray((vec * values) @ vec.T)
            out.setflags(write=False)  # kept for the next period
            return out

        return fn(decay), fn(-np.expm1(-x)), fn(ramp)


@dataclass(frozen=True, eq=False)
class ObserverState:
    """Auxiliary vector q of eq (7)-(8), shape (3,), [N, N, N m]."""

    q: FloatArray


def initial_state(
    cfg: ObserverConfig, nu0: ArrayLike, d_hat0: ArrayLike = (0.0, 0.0, 0.0)
) -> ObserverState:
    """q0 chosen so that the first estimate equals d_hat0 (zero: no prior knowledge)."""
    return ObserverState(np.asarray(d_hat0, float) - mv(cfg.K0M, nu0))


def estimate(cfg: ObserverConfig, state: ObserverState, nu: ArrayLike) -> FloatArray:
    """Eq (7): d_hat = q + K0 M nu. Body frame, shape (3,), [N, N, N m]."""
    return np.asarray(state.q + mv(cfg.K0M, nu))


def propagate(
    cfg: ObserverConfig,
    state: ObserverState,
    nu: ArrayLike,
    nu_next: ArrayLike,
    tau: ArrayLike,
    dt: float,
) -> ObserverState:
    """Eq (8)/(24) from sample k to k+1 [s], exact for constant tau and linear nu (module doc).

    nu, nu_next: body velocity at samples k and k+1, shape (3,). tau: generalized thrust acting
    over the sample, shape (3,): commanded B tau_c for eq (8), applied B tau_p for eq (24).
    """
    k0m_minus_d = cfg.K0M_minus_D
    t = np.asarray(tau, float)
    v0 = mv(k0m_minus_d, nu) + t
    v1 = mv(k0m_minus_d, nu_next) + t
    phi, step_gain, ramp_gain = cfg.gains(dt)
    return ObserverState(mv(phi, state.q) - mv(step_gain, v0) - mv(ramp_gain, v1 - v0))
