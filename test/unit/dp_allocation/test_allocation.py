"""Allocation core: exact when unsaturated, never beyond limits, singular B rejected."""

import math

import numpy as np
import pytest

from dp_allocation.allocation import AllocationConfig, allocate, feasibility
from dp_common.thrusters import CS2_THRUSTERS, Thruster

LIMITED = tuple(
    Thruster(t.name, t.x, t.y, t.kind, lim)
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


@pytest.mark.parametrize("method", ["clip", "scale"])
def test_one_demand_is_its_row_of_a_batch(method: str) -> None:
    """One demand takes a float path (allocation._allocate_one), a batch numpy's: same result."""
    cfg = AllocationConfig(LIMITED, method)
    batch = allocate(cfg, RNG_TAUS)
    assert batch.saturated.any() and not batch.saturated.all()
    for i, tau in enumerate(RNG_TAUS):
        one = allocate(cfg, tau)
        for name in ("u", "u_unconstrained", "tau_achieved"):
            np.testing.assert_allclose(
                getattr(one, name), getattr(batch, name)[i], rtol=0, atol=1e-13
            )
        assert one.saturated is bool(batch.saturated[i])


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


def _cost(cfg: AllocationConfig, u: np.ndarray, tau: np.ndarray) -> float:
    r = np.asarray(cfg.weights) * (cfg.B @ u - tau)
    return float(r @ r)


@pytest.mark.parametrize("tau", RNG_TAUS)
def test_qp_allocation_is_the_box_constrained_optimum(tau: np.ndarray) -> None:
    cfg = AllocationConfig(LIMITED, "qp", weights=(1.0, 1.0, 10.0))
    u = allocate(cfg, tau).u
    assert np.all(np.abs(u) <= cfg.limits + 1e-12)
    # KKT: zero gradient on free thrusters, pointing out of the box on saturated ones
    w = np.asarray(cfg.weights)
    grad = 2 * (w[:, None] * cfg.B).T @ (w * (cfg.B @ u - tau))
    at_max, at_min = u >= cfg.limits - 1e-9, u <= -cfg.limits + 1e-9
    free = ~(at_max | at_min)
    np.testing.assert_allclose(grad[free], 0.0, atol=1e-8)
    assert np.all(grad[at_max] <= 1e-8) and np.all(grad[at_min] >= -1e-8)
    for method in ("clip", "scale"):
        other = allocate(AllocationConfig(LIMITED, method, weights=cfg.weights), tau).u
        assert _cost(cfg, u, tau) <= _cost(cfg, other, tau) + 1e-9


def test_qp_priority_weights_protect_the_heading() -> None:
    tau = np.array([30.0, -12.0, 1.5])  # far beyond the 4/4/2 N box
    plain = allocate(AllocationConfig(LIMITED, "qp"), tau).tau_achieved
    heading_first = allocate(AllocationConfig(LIMITED, "qp", weights=(1.0, 1.0, 100.0)), tau)
    assert abs(heading_first.tau_achieved[2] - tau[2]) < abs(plain[2] - tau[2])
    assert abs(heading_first.tau_achieved[2] - tau[2]) < 0.1 * abs(plain[2] - tau[2])


def test_qp_with_a_demand_inside_the_box_is_exact() -> None:
    cfg = AllocationConfig(LIMITED, "qp")
    a = allocate(cfg, [-1.0, -1.0, -0.1])
    np.testing.assert_allclose(a.tau_achieved, [-1.0, -1.0, -0.1], atol=1e-12)


@pytest.mark.parametrize(
    ("limits", "d", "feasible", "margin"),
    [
        ([4.0, 4.0, 2.0], [1.0, 1.0, 0.1], True, 1 - 2.93 / 4),  # DESIGN.md: paper_saturated
        ([1.0, 1.0, 1.5], [1.0, 1.0, 0.1], False, 1 - 2.93),  # small thrusters cannot hold it
        ([1.0, 1.0, 1.5], [0.3, 0.3, 0.03], True, 1 - 0.879),
    ],
)
def test_feasibility_of_holding_the_steady_disturbance(limits, d, feasible, margin) -> None:
    thrusters = tuple(
        Thruster(t.name, t.x, t.y, t.kind, lim)
        for t, lim in zip(CS2_THRUSTERS, limits, strict=True)
    )
    report = feasibility(AllocationConfig(thrusters), -np.asarray(d))
    assert report.feasible is feasible
    assert report.margin == pytest.approx(margin, abs=5e-3)
    text = report.describe(tuple(t.name for t in thrusters))
    assert ("FEASIBLE" if feasible else "INFEASIBLE") in text and "stern_starboard" in text


def test_bad_weights_are_rejected() -> None:
    with pytest.raises(ValueError, match="allocation weights must be 3 finite numbers > 0"):
        AllocationConfig(weights=(1.0, 0.0, 1.0))
