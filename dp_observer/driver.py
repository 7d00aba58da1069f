"""The observer and the state estimator driven sample by sample: the one loop the in-process
simulation, the observer node and the offline re-estimate of a bag all use.

`navigate`: eta_hat, nu_hat from the sensor sample (`dp_observer.estimator`); `track`: d_hat
from nu_hat and the thrust (the paper's observer).

Per sample k: d_hat_k from q_k and nu_k (eq 7), with q_k advanced from q_k-1 by the thrust that
acted over [t_k-1, t_k] (eq 8 / 24, `observer.propagate`). The track remembers the sample it was
last advanced to, so the caller only hands over what is new.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dp_common.arrays import FloatArray
from dp_observer.estimator import EstimatorConfig, EstimatorState
from dp_observer.estimator import estimate as estimate_nav
from dp_observer.estimator import initial_state as initial_state_nav
from dp_observer.estimator import step as step_nav
from dp_observer.observer import ObserverConfig, ObserverState, estimate, initial_state, propagate


@dataclass(frozen=True, eq=False)
class ObserverTrack:
    """The observer state q after sample k and that sample's nu, shape (3,) each."""

    q: ObserverState
    nu: FloatArray


def track(
    cfg: ObserverConfig | None,
    previous: ObserverTrack | None,
    nu: ArrayLike,
    thrust: ArrayLike | None = None,
    dt: float = 0.0,
    d_hat0: ArrayLike | None = None,
) -> tuple[FloatArray, ObserverTrack | None]:
    """(d_hat at the new sample with velocity nu, the track advanced to it).

    previous None: the first sample (q chosen so that d_hat = d_hat0, default 0; a restart
    after a gap passes the last estimate). Otherwise thrust is the generalized thrust over the
    dt [s] since the previous sample. cfg None: no observer, zeros.
    """
    n = np.asarray(nu, dtype=float)
    if cfg is None:
        return np.zeros_like(n), None
    if previous is None:
        q = initial_state(cfg, n, np.zeros(3) if d_hat0 is None else d_hat0)
    else:
        if thrust is None:
            raise ValueError("observer track: the thrust since the previous sample is required")
        q = propagate(cfg, previous.q, previous.nu, n, thrust, dt)
    return estimate(cfg, q, n), ObserverTrack(q, n)


def retuned(old: ObserverConfig, new: ObserverConfig, current: ObserverTrack) -> ObserverTrack:
    """The track under a new gain, re-seeded so that the estimate does not jump."""
    d_hat = estimate(old, current.q, current.nu)
    return ObserverTrack(initial_state(new, current.nu, d_hat), current.nu)


@dataclass(frozen=True, eq=False)
class NavigationTrack:
    """The estimator after sample k: its state (passive) and the estimate it gave."""

    state: EstimatorState | None
    eta: FloatArray
    nu: FloatArray


def navigate(
    cfg: EstimatorConfig,
    previous: NavigationTrack | None,
    y: FloatArray | None,
    nu_m: FloatArray | None,
    thrust: ArrayLike | None = None,
    dt: float = 0.0,
    fix: NDArray[np.bool_] | None = None,
) -> tuple[FloatArray, FloatArray, NavigationTrack]:
    """(eta_hat, nu_hat) at the new sample from its measurement (y: position and heading,
    nu_m: velocity; None where the sample has none; fix: the members of a batch that have one)
    and the thrust over the dt [s] since the previous sample. passthrough: the measurement
    itself (held between fixes), so with ideal sensors the control side sees exactly the true
    state."""
    if previous is None and (y is None or (fix is not None and not np.all(fix))):
        raise ValueError("estimator: the first sample has no position fix")
    if cfg.kind == "passthrough":
        if nu_m is None and previous is None:
            raise ValueError("estimator passthrough: the first sample has no velocity")
        eta = _held(y, fix, previous.eta if previous is not None else None)
        nu = _held(nu_m, fix, previous.nu if previous is not None else None)
        return eta, nu, NavigationTrack(None, eta, nu)
    if previous is None:
        assert y is not None
        state = initial_state_nav(cfg, y, nu_m)
    else:
        if thrust is None:
            raise ValueError("estimator: the thrust since the previous sample is required")
        assert previous.state is not None
        state = step_nav(cfg, previous.state, thrust, dt, y, nu_m, fix)
    eta, nu, _ = estimate_nav(state)
    return eta, nu, NavigationTrack(state, eta, nu)


def _held(
    new: FloatArray | None, fix: NDArray[np.bool_] | None, last: FloatArray | None
) -> FloatArray:
    """The new measurement where there is one, else the last value."""
    if new is None:
        assert last is not None
        return last
    if fix is None or last is None:
        return new
    return np.asarray(np.where(fix, new, last))
