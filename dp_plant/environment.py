"""The environment acting on the vessel: a stateful, seeded step that the plant state owns.

An environment model is a frozen config with two pure functions:
    state_0 = model.initial(seed)
    d_k, state_k+1 = model.step(state_k, t_k, dt, eta_k, nu_k)
d_k is the body-frame disturbance force [N, N, N m] of eq (2), held over [t_k, t_k + dt]. The
state carries whatever the model needs (random generator state, filter states), so a seeded
scenario is reproducible and the plant node and the in-process loop step it identically.
`steady()` is the mean force, for the feasibility check (can the thrusters hold it?).
Today's one model is the paper's constant d; stochastic seas plug in here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.validation import vector


class Environment(Protocol):
    def initial(self, seed: int) -> Any: ...

    def step(
        self, state: Any, t: float, dt: float, eta: FloatArray, nu: FloatArray
    ) -> tuple[FloatArray, Any]: ...

    def steady(self) -> FloatArray: ...


@dataclass(frozen=True, eq=False)
class ConstantDisturbance:
    """The paper's case: a constant body-frame disturbance d [N, N, N m], shape (3,)."""

    d: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "d", vector("disturbance.d", self.d, 3))

    def initial(self, seed: int) -> None:
        return None

    def step(
        self, state: None, t: float, dt: float, eta: FloatArray, nu: FloatArray
    ) -> tuple[FloatArray, None]:
        return self.d.copy(), None

    def steady(self) -> FloatArray:
        return self.d.copy()


MODELS = {"constant": ConstantDisturbance}
