"""Reference model core (dp_control.reference_model): limits, the short way round, sample time,
validation."""

import math

import numpy as np
import pytest

from dp_control.reference_model import (
    ReferenceModelConfig,
    initial_reference,
    reference_step,
)


def test_reference_reaches_the_setpoint_within_its_velocity_and_acceleration_limits() -> None:
    cfg = ReferenceModelConfig()
    state = initial_reference([5.0, 5.0, math.radians(10)])
    target = np.array([10.0, 10.0, 0.0])
    for _ in range(12000):  # 120 s at 100 Hz
        state = reference_step(cfg, state, target, 0.01)
        assert np.all(np.abs(state.eta_d_dot) <= cfg.v_max + 1e-12)
        assert np.all(np.abs(state.eta_d_ddot) <= cfg.a_max + 1e-12)
    np.testing.assert_allclose(state.eta_d, target, atol=1e-3)
    np.testing.assert_allclose(state.eta_d_dot, 0.0, atol=1e-4)


def test_reference_turns_the_short_way_round() -> None:
    state = initial_reference([0.0, 0.0, math.radians(-179)])
    for _ in range(100):
        state = reference_step(ReferenceModelConfig(), state, [0.0, 0.0, math.radians(179)], 0.1)
    assert state.eta_d_dot[2] <= 0.0 and state.eta_d[2] < math.radians(-179)


def test_reference_sample_time_does_not_change_the_path() -> None:
    cfg = ReferenceModelConfig()
    fine, coarse = initial_reference([0, 0, 0]), initial_reference([0, 0, 0])
    for _ in range(1000):
        fine = reference_step(cfg, fine, [1.0, -2.0, 0.5], 0.01)
    for _ in range(10):
        coarse = reference_step(cfg, coarse, [1.0, -2.0, 0.5], 1.0)  # sub-stepped inside
    np.testing.assert_allclose(coarse.eta_d, fine.eta_d, atol=1e-9)


def test_reference_sub_step_sets_the_euler_error_and_is_validated() -> None:
    # explicit Euler: halving the sub-step halves the error against a much finer path
    def path(step: float) -> np.ndarray:
        cfg, state = ReferenceModelConfig(max_step_s=step), initial_reference([0, 0, 0])
        for _ in range(20):
            state = reference_step(cfg, state, [1.0, -2.0, 0.5], 0.5)
        return state.eta_d

    exact = path(0.0005)
    coarse, fine = (np.abs(path(h) - exact).max() for h in (0.02, 0.01))
    assert 1.6 < coarse / fine < 2.4
    with pytest.raises(ValueError, match=r"reference_model.max_step_s must be in \(0, 1\] s"):
        ReferenceModelConfig(max_step_s=0.0)


def test_reference_config_rejects_non_positive_limits() -> None:
    with pytest.raises(ValueError, match=r"reference_model.v_max must be > 0 per DOF"):
        ReferenceModelConfig(v_max=np.array([0.2, 0.0, 0.1]))
