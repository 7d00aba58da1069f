"""One sample of the DP controller: reference model -> backstepping law -> fuzzy compensation.

tau = -K2 z2 + D nu - d_hat + M phi_dot - omega_hat^T xi(z2) - eps_hat   (eq 27; without the
fuzzy terms it is eq 15). The reference model (optional) turns the setpoint into eta_d(t) with
its rates; without it eta_d is the setpoint itself. Adaptive and reference states advance by the
time between samples (from stamps in the node), so the node and the in-process loop agree.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_control import fuzzy as fz
from dp_control.reference_model import (
    ReferenceModelConfig,
    ReferenceState,
    initial_reference,
    reference_step,
)


class ControlLaw(Protocol):
    """A DP control law: the generalized force demand for one sample, the velocity error that
    drives the fuzzy compensator (z2 of eq 14 for backstepping), body frame, (3,) each, and
    the law's own memory for the next sample (None for a static law; the PID's integral).
    memory is None at the first sample; dt [s] is the time since the previous one (None first).
    """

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
    ) -> tuple[FloatArray, FloatArray, Any]: ...


@dataclass(frozen=True, eq=False)
class ControllerConfig:
    law: ControlLaw  # backstepping (eq 12-15) or the PID baseline, by the `law` parameter
    fuzzy: fz.FuzzyConfig | None = None  # None: eq (15), no saturation compensation
    reference: ReferenceModelConfig | None = None  # None: eta_d is the setpoint


@dataclass(frozen=True, eq=False)
class ControllerState:
    fuzzy: fz.FuzzyState | None = None
    reference: ReferenceState | None = None
    last_z2: FloatArray | None = None
    last_t: float | None = None
    law: Any = None  # the law's memory (the PID's integral)


@dataclass(frozen=True, eq=False)
class ControllerOutput:
    tau: FloatArray  # generalized force demand, (3,)
    z2: FloatArray
    eta_d: FloatArray
    compensation: FloatArray  # omega_hat^T xi + eps_hat (zero without fuzzy)


def controller_step(
    cfg: ControllerConfig,
    state: ControllerState,
    t: float,
    eta: ArrayLike,
    nu: ArrayLike,
    d_hat: ArrayLike,
    setpoint: ArrayLike,
) -> tuple[ControllerOutput, ControllerState]:
    """The control of the sample at time t [s]; returns the output and the next state."""
    dt = None if state.last_t is None else t - state.last_t
    ref = state.reference
    if cfg.reference is not None:
        if ref is None:
            ref = initial_reference(eta)
        elif dt is not None and dt > 0:
            ref = reference_step(cfg.reference, ref, setpoint, dt)
        eta_d, eta_d_dot, eta_d_ddot = ref.eta_d, ref.eta_d_dot, ref.eta_d_ddot
    else:
        eta_d = np.asarray(setpoint, float)
        eta_d_dot = eta_d_ddot = np.zeros_like(eta_d)
    weights = state.fuzzy
    if cfg.fuzzy is not None:
        if weights is None:
            weights = fz.initial_fuzzy(cfg.fuzzy)
        elif state.last_z2 is not None and dt is not None and dt > 0:
            weights = fz.update(cfg.fuzzy, weights, state.last_z2, dt)
    tau, z2, memory = cfg.law.force(state.law, dt, eta, nu, d_hat, eta_d, eta_d_dot, eta_d_ddot)
    comp = (
        fz.compensation(cfg.fuzzy, weights, z2)
        if cfg.fuzzy is not None and weights is not None
        else np.zeros_like(tau)
    )
    out = ControllerOutput(tau - comp, z2, np.asarray(eta_d, float), comp)
    return out, replace(state, fuzzy=weights, reference=ref, last_z2=z2, last_t=t, law=memory)


def restarted(state: ControllerState) -> ControllerState:
    """The state to go on with after a gap in the inputs: the fuzzy weights and the reference
    model start afresh (the reference at the next pose, so the demand does not jump), the law
    keeps its memory (the PID's integral: the steady load it has learnt); nothing adapts or
    integrates over the gap itself."""
    return ControllerState(law=state.law)


def adaptive_peak(state: ControllerState) -> tuple[float, float]:
    """(max |omega_hat|, max |eps_hat|) of the current adaptive state (0 without fuzzy)."""
    if state.fuzzy is None:
        return 0.0, 0.0
    return float(np.abs(state.fuzzy.omega).max()), float(np.abs(state.fuzzy.eps).max())
