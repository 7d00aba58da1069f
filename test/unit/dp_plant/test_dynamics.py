"""RK4 of eq (1)-(2) (dp_plant.dynamics): one vessel in float arithmetic takes the batch path's
stages, with and without a current."""

from __future__ import annotations

import numpy as np
import pytest

from dp_common.vessel import VesselModel
from dp_plant.dynamics import rk4_step

MODEL = VesselModel(
    M=[[25.8, 0.0, 0.0], [0.0, 33.8, 1.0948], [0.0, 1.0948, 2.76]],
    D=[[0.72, 0.0, 0.0], [0.0, 0.86, -0.11], [0.0, -0.11, 0.5]],
)  # CyberShip II-like, with the sway-yaw coupling


@pytest.mark.parametrize("with_current", [False, True])
def test_one_vessel_equals_the_batch_of_one(with_current: bool) -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        eta, nu = rng.normal(size=3) * [10.0, 10.0, 3.0], rng.normal(size=3) * 0.3
        tau, d = rng.normal(size=3), rng.normal(size=3)
        current = rng.normal(size=2) * 0.2 if with_current else None
        one = rk4_step(eta, nu, tau, d, MODEL, 0.05, 4, current)
        batch = rk4_step(
            eta[None], nu[None], tau[None], d[None], MODEL, 0.05, 4,
            None if current is None else current[None],
        )  # fmt: skip
        for a, b in zip(one, batch, strict=True):
            assert a.shape == (3,)
            np.testing.assert_allclose(a, b[0], rtol=1e-14, atol=1e-15)

