"""The sea as a list of components: a new model is one class (start, act, advance), its draws
come after the others' (theirs unchanged), and what it does adds to the force."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dp_common.arrays import FloatArray
from dp_plant.environment import Bias, Effect, Froude, Weather, Wind


@dataclass(frozen=True, eq=False)
class Swell:
    """A made-up component: a force of amplitude `a` [N] in surge, random in sign each step."""

    a: float
    part: str = "bias"  # reported with the bias (the truth topic has no column of its own)
    draws: int = 1

    @property
    def on(self) -> bool:
        return True

    @property
    def random(self) -> bool:
        return True

    def start(self, seed: Any, w: FloatArray, froude: Froude) -> Any:
        return np.sign(w[..., 0:1])

    def act(self, state: Any, t: float, psi: Any, nu: FloatArray, froude: Froude) -> Effect:
        force = np.concatenate([self.a * state, np.zeros_like(state), np.zeros_like(state)], -1)
        return Effect(force, None, force)

    def advance(self, state: Any, dt: float, w: FloatArray, froude: Froude) -> Any:
        return np.sign(w[..., 0:1])


def _forces(weather: Weather, steps: int = 50) -> np.ndarray:
    state, out = weather.initial(4), []
    for k in range(steps):
        sea, state = weather.step(state, 0.1 * k, 0.1, np.zeros(3), np.zeros(3))
        out.append(sea.force)
    return np.asarray(out)


def test_a_new_component_adds_its_force_and_leaves_the_others_noise_alone() -> None:
    bias, wind = Bias(np.array([0.2, 0.1, 0.01]), 30.0), Wind(speed=8.0, gust_sigma=2.0)
    plain = Weather(d=np.array([1.0, 0.0, 0.0]), bias=bias, wind=wind)
    swell = Weather(d=np.array([1.0, 0.0, 0.0]), bias=bias, wind=wind, extra=(Swell(0.5),))
    assert swell.draws == plain.draws + 1
    difference = _forces(swell) - _forces(plain)
    np.testing.assert_allclose(np.abs(difference[:, 0]), 0.5, atol=1e-12)  # its own sign
    np.testing.assert_array_equal(difference[:, 1:], 0.0)  # the bias and the wind as before
