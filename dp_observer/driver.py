"""The observer driven sample by sample: the one loop the in-process simulation, the observer
node and the offline re-estimate of a bag all use.

Per sample k: d_hat_k from q_k and nu_k (eq 7), with q_k advanced from q_k-1 by the thrust that
acted over [t_k-1, t_k] (eq 8 / 24, `observer.propagate`). The track remembers the sample it was
last advanced to, so the caller only hands over what is new.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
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
) -> tuple[FloatArray, ObserverTrack | None]:
    """(d_hat at the new sample with velocity nu, the track advanced to it).

    previous None: the first sample (q chosen so that d_hat = 0). Otherwise thrust is the
    generalized thrust over the dt [s] since the previous sample. cfg None: no observer, zeros.
    """
    n = np.asarray(nu, dtype=float)
    if cfg is None:
        return np.zeros(3), None
    if previous is None:
        q = initial_state(cfg, n)
    else:
        if thrust is None:
            raise ValueError("observer track: the thrust since the previous sample is required")
        q = propagate(cfg, previous.q, previous.nu, n, thrust, dt)
    return estimate(cfg, q, n), ObserverTrack(q, n)


def retuned(old: ObserverConfig, new: ObserverConfig, current: ObserverTrack) -> ObserverTrack:
    """The track under a new gain, re-seeded so that the estimate does not jump."""
    d_hat = estimate(old, current.q, current.nu)
    return ObserverTrack(initial_state(new, current.nu, d_hat), current.nu)
