"""The wave-filtering estimator's step (dp_observer.estimator): one vessel in float arithmetic
takes the batch path's operations (equal to the rounding of the matrix products' summation
order), with and without the wave filter, a fix and a velocity measurement."""

from __future__ import annotations

import numpy as np
import pytest

from dp_common.vessel import VesselModel
from dp_observer.estimator import EstimatorConfig, EstimatorState, step

MODEL = VesselModel(
    M=[[25.8, 0.0, 0.0], [0.0, 33.8, 1.0948], [0.0, 1.0948, 2.76]],
    D=[[0.72, 0.0, 0.0], [0.0, 0.86, -0.11], [0.0, -0.11, 0.5]],
)  # CyberShip II-like, with the sway-yaw coupling


def _batch(v: np.ndarray | None) -> np.ndarray | None:
    return None if v is None else v[None]


@pytest.mark.parametrize(
    "cfg",
    [
        EstimatorConfig(kind="passive", model=MODEL),
        EstimatorConfig(kind="passive", model=MODEL, wave_filter=False),
        EstimatorConfig(kind="passive", model=MODEL, every=3, substeps=4, wave_period=7.0),
    ],
    ids=["wave filter", "no wave filter", "every 3, 4 sub-steps"],
)
def test_one_vessel_equals_the_batch_of_one(cfg: EstimatorConfig) -> None:
    rng = np.random.default_rng(11)
    for trial in range(150):
        x = rng.normal(size=15) * 3.0
        x[8] = rng.uniform(-10.0, 10.0)  # a heading beyond +-pi: wrapped in the error
        tau = rng.normal(size=3)
        y = rng.normal(size=3) * 4.0 if trial % 3 else None  # no fix every third sample
        nu_m = rng.normal(size=3) if trial % 2 else None
        one = step(cfg, EstimatorState(x, y, nu_m), tau, 0.05, y, nu_m)
        batch = step(
            cfg, EstimatorState(x[None], _batch(y), _batch(nu_m)), tau[None], 0.05,
            _batch(y), _batch(nu_m),
        )  # fmt: skip
        assert one.x.shape == (15,)
        np.testing.assert_allclose(one.x, batch.x[0], rtol=1e-14, atol=1e-15)
