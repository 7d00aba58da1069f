"""Allocation core: exact when unsaturated, never beyond limits, singular B rejected."""

import math

import numpy as np
import pytest

from dp_allocation.allocation import AllocationConfig, allocate
from dp_plant.thrusters import CS2_THRUSTERS, Thruster

LIMITED = tuple(
    Thruster(t.name, t.x, t.y, t.axis, lim)
    for t, lim in zip(CS2_THRUSTERS, [4.0, 4.0, 2.0], strict=True)
)
RNG_TAUS = np.random.default_rng(7).normal(scale=[20.0, 10.0, 3.0], size=(25, 3))


@pytest.mark.parametrize("tau", RNG_TAUS)
def test_unlimited_allocation_reproduces_tau_exactly(tau: np.ndarray) -> None:
    cfg = AllocationConfig()
    a = allocate(cfg, tau)
    np.testing.assert_allclose(cfg.B @ a.u, tau, atol=1e-12)
    np.testing.assert_allclose(a.tau_achieved, tau, atol=1e-12)
    assert not a.saturated


@pytest.mark.parametrize("method", ["clip", "scale"])
@pytest.mark.parametrize("tau", RNG_TAUS)
def test_saturated_allocation_never_exceeds_limits(method: str, tau: np.ndarray) -> None:
    cfg = AllocationConfig(LIMITED, method)
    a = allocate(cfg, tau)
    assert np.all(np.abs(a.u) <= cfg.limits + 1e-12)
    np.testing.assert_allclose(a.tau_achieved, cfg.B @ a.u)
    assert a.saturated == bool(np.any(np.abs(a.u_unconstrained) > cfg.limits))


@pytest.mark.parametrize("tau", RNG_TAUS)
def test_scaling_keeps_the_direction_of_the_demand(tau: np.ndarray) -> None:
    a = allocate(AllocationConfig(LIMITED, "scale"), tau)
    cos = a.tau_achieved @ tau / (np.linalg.norm(a.tau_achieved) * np.linalg.norm(tau))
    assert cos == pytest.approx(1.0, abs=1e-12)


def test_small_demand_within_limits_is_exact_even_with_limits() -> None:
    cfg = AllocationConfig(LIMITED, "clip")
    tau = np.array([-1.0, -1.0, -0.1])
    a = allocate(cfg, tau)
    np.testing.assert_allclose(a.tau_achieved, tau, atol=1e-12)
    np.testing.assert_allclose(a.u, [1.93, -2.93, -1.0], atol=5e-3)


def test_singular_b_is_rejected_at_configuration_time() -> None:
    same_line = (
        Thruster("a", -0.5, 0.1, "surge"),
        Thruster("b", -0.5, 0.1, "surge"),
        Thruster("c", 0.4, 0.0, "sway"),
    )
    with pytest.raises(ValueError, match="B is singular or ill-conditioned"):
        AllocationConfig(same_line)


def test_too_few_thrusters_are_rejected() -> None:
    with pytest.raises(ValueError, match="at least 3 thrusters"):
        AllocationConfig(CS2_THRUSTERS[:2])


def test_bad_tau_is_rejected() -> None:
    with pytest.raises(ValueError, match="tau must be 3 finite numbers"):
        allocate(AllocationConfig(), [1.0, math.nan, 0.0])
