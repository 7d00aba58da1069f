"""The saturated paper case in process: what each part of the design buys, with numbers."""


import numpy as np
import pytest

from dp_hil.analysis.variants import (
    growing_signals,
    not_growing,
    run_in_process,
    table,
    variant_scenarios,
)
from dp_hil.scenario.scenario import load_scenario, merged, read_scenario_data, scenario_from_dict
from dp_hil.sim.closed_loop import simulate, simulate_with_adaptation
from dp_hil.sim.metrics import compute_metrics
from test.paths import SCENARIOS

SATURATED = SCENARIOS / "paper_saturated.yaml"
SMALL = SATURATED.with_name("cs2_small_thrusters.yaml")


def _variant(**overrides):
    return scenario_from_dict(merged(read_scenario_data(SATURATED), overrides))


def _k0(scn) -> np.ndarray:
    k0 = scn.observer.config.K0
    assert np.count_nonzero(k0 - np.diag(np.diag(k0))) == 0  # the closed forms below: diagonal
    return np.diag(k0)


def test_direction_preserving_scaling_with_eq_24_converges() -> None:
    scn = _variant(allocation={"method": "scale"})
    m = compute_metrics(simulate(scn), scn.eta_d)
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 40.0
    assert m["final_heading_error_deg"] < 1.0
    assert np.linalg.norm(np.subtract(m["dhat_final"], m["d_true_final"])) < 1e-2
    assert max(m["max_abs_thrust_N"].values()) <= 4.0 + 1e-12


def test_per_thruster_clipping_loses_the_heading() -> None:
    # eq (22) taken literally: the yaw moment is what clipping the stern pair destroys
    scn = _variant(allocation={"method": "clip"})
    m = compute_metrics(simulate(scn), scn.eta_d)
    assert m["settling_time_s"] is None
    assert m["final_heading_error_deg"] > 45.0
    assert m["saturated_fraction"] > 0.95


def test_eq_8_under_saturation_estimates_the_deficit_not_the_disturbance() -> None:
    scn = _variant(allocation={"method": "scale"}, observer_thrust="commanded")
    m = compute_metrics(simulate(scn), scn.eta_d)
    assert np.linalg.norm(np.subtract(m["dhat_final"], m["d_true_final"])) > 10.0


@pytest.mark.parametrize("method", ["clip", "scale", "qp"])
def test_eq_24_error_is_the_closed_form_even_when_saturated(method: str) -> None:
    # d_hat_dot = K0 (d - d_hat) whatever the thrusters do: the estimate cannot wind up
    scn = _variant(allocation={"method": method}).with_timing(duration_s=30.0)
    traj = simulate(scn)
    assert np.mean(np.any(np.abs(traj.tau_applied - traj.tau_cmd) > 1e-9, axis=1)) > 0.5
    d = traj.d_true[0]
    closed_form = d + np.exp(-np.outer(traj.t, _k0(scn))) * (traj.d_hat[0] - d)
    np.testing.assert_allclose(traj.d_hat, closed_form, rtol=0, atol=1e-4)


@pytest.mark.parametrize("method", ["clip", "scale", "qp"])
def test_eq_8_filters_disturbance_plus_saturation_deficit(method: str) -> None:
    # d_hat_dot = K0 (d + B(tau_p - tau_c) - d_hat): with tau_c = g - d_hat the estimate
    # integrates d + B tau_p - g, i.e. it winds up while the demand g - d is out of reach
    scn = _variant(allocation={"method": method}, observer_thrust="commanded").with_timing(
        duration_s=30.0
    )
    traj = simulate(scn)
    a = np.exp(-_k0(scn) * scn.dt)
    target = traj.d_true + traj.tau_applied - traj.tau_cmd
    one_step = a * traj.d_hat[:-1] + (1.0 - a) * target
    np.testing.assert_allclose(traj.d_hat[1:], one_step, rtol=0, atol=1e-5)
    assert np.abs(np.diff(traj.d_hat, axis=0)).max() > 1.0  # the deficit is large


def _weak_stern(source: str):
    data = read_scenario_data(SATURATED)
    thrusters = [dict(t) for t in data["vessel"]["thrusters"]]
    thrusters[1]["max_thrust_N"] = 3.2  # the allocator still plans with 4 N; holding d needs 2.93
    return scenario_from_dict(
        merged(data, {"vessel": {"thrusters": thrusters}, "observer_thrust": source})
    )


def test_allocated_thrust_is_the_applied_thrust_when_the_limits_agree() -> None:
    applied = simulate(_variant(observer_thrust="applied"))
    allocated = simulate(_variant(observer_thrust="allocated"))
    np.testing.assert_allclose(allocated.d_hat, applied.d_hat, rtol=0, atol=1e-12)
    np.testing.assert_allclose(allocated.eta, applied.eta, rtol=0, atol=1e-12)


def test_allocated_thrust_with_a_weak_thruster_errs_by_the_bounded_deficit() -> None:
    # eq 24 fed B u instead of B tau_p: d_hat filters d + B(tau_p - u), and that deficit is
    # bounded by the gap between the two limits, so nothing winds up (unlike eq 8)
    scn = _weak_stern("allocated")
    traj = simulate(scn)
    deficit = traj.tau_applied - traj.u_cmd @ scn.allocator.config.B.T  # B (tau_p - u)
    assert np.abs(deficit).max() > 0.1
    # a first-order filter of d + deficit: |d_hat - d| <= decayed initial error + max |deficit|
    decay = np.exp(-np.outer(traj.t, _k0(scn)))
    bound = decay * np.abs(traj.d_hat[0] - traj.d_true[0]) + np.abs(deficit).max(axis=0)
    assert np.all(np.abs(traj.d_hat[1:] - traj.d_true) <= bound[1:] + 1e-4)  # + discretization
    assert growing_signals(scn, horizon_s=120.0) == []
    exact = simulate(_weak_stern("applied"))
    assert np.abs(exact.d_hat[-1] - exact.d_true[-1]).max() < 1e-6


VARIANTS = dict(variant_scenarios(SATURATED))


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_every_eq_24_variant_stays_bounded_and_eq_8_winds_up(name: str) -> None:
    # Fed the commanded force, the observer takes the saturation deficit for disturbance and
    # the law asks for ever more: d_hat grows. Fed the applied force (eq 24) nothing grows, and
    # behind the reference model the demand stays inside the box often enough that eq 8 recovers.
    # 120 s: over 40 s a bounded variant (clip/eq24) still looks as if nu grew.
    growing = growing_signals(VARIANTS[name], horizon_s=120.0)
    if name.endswith("/eq8"):
        assert "d_hat" in growing and "tau_cmd" in growing, name
    else:
        assert growing == [], (name, growing)


def test_the_table_row_carries_the_long_horizon_verdict() -> None:
    row = run_in_process(VARIANTS["clip/eq8"].with_timing(duration_s=10.0), horizon_s=40.0)
    # the verdict comes from the long run (eq 8's wind-up shows within 40 s), not from the
    # table's own 10 s window
    assert row["bounded_horizon_s"] == 40.0
    assert row["bounded"] is False and "d_hat" in row["growing"]
    assert "| NO: " in table([("clip/eq8", row)]) and "bounded (40 s)" in table([("x", row)])


def test_adaptive_states_stay_bounded_in_a_long_persistently_saturated_run() -> None:
    # the worst case for the weights: clipping keeps z2 large for the whole run
    scn = _variant(allocation={"method": "clip"}, fuzzy={"enabled": True}).with_timing(
        duration_s=600.0
    )
    traj, adaptive = simulate_with_adaptation(scn)
    omega_peak = adaptive[:, 0].max()
    assert np.all(np.isfinite(traj.eta)) and np.all(np.isfinite(traj.tau_cmd))
    assert not_growing(np.linalg.norm(traj.d_hat, axis=1))
    assert not_growing(np.linalg.norm(traj.tau_cmd, axis=1))
    # leakage bound of the weight law: |omega_hat| <= max |z2| / K3 (z2 <= |nu| + |phi|)
    z2_bound = (
        np.abs(traj.nu).max()
        + 2.0 * np.linalg.norm(traj.eta[:, :2] - scn.eta_d[:2], axis=1).max()
        + 2.0 * np.pi
    )
    assert (
        scn.controller.config.fuzzy is not None
        and omega_peak <= z2_bound / scn.controller.config.fuzzy.K3
    )


def test_small_thrusters_hold_the_small_disturbance() -> None:
    scn = load_scenario(SMALL)
    m = compute_metrics(simulate(scn), scn.eta_d)
    assert m["settling_time_s"] is not None
    assert max(m["max_abs_thrust_N"].values()) <= 1.5 + 1e-12
    np.testing.assert_allclose(m["dhat_final"], [0.3, 0.3, 0.03], atol=1e-3)


@pytest.mark.parametrize("method", ["clip", "scale", "qp"])
def test_thrust_never_exceeds_the_physical_limits(method: str) -> None:
    scn = _variant(allocation={"method": method}, fuzzy={"enabled": True}).with_timing(
        duration_s=10.0
    )
    traj = simulate(scn)
    assert np.all(np.abs(traj.u_applied) <= scn.plant.config.limits + 1e-12)
