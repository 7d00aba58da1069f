"""Plant core: B of eq (4), RK4 against the closed form, saturation of eq (22)."""

import math

import numpy as np
import pytest

from dp_common.thrusters import CS2_THRUSTERS, Thruster, saturate, thrust_matrix
from dp_common.vessel import VesselModel
from dp_plant.dynamics import rk4_step
from dp_plant.environment import Weather
from dp_plant.plant import PlantConfig, initial_state, plant_step

PAPER_B = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.075, -0.075, 0.465]])


def test_cs2_thrust_matrix_is_the_papers_b() -> None:
    np.testing.assert_allclose(thrust_matrix(CS2_THRUSTERS), PAPER_B)


def test_holding_the_paper_disturbance_needs_the_design_thrusts() -> None:
    u = np.linalg.solve(PAPER_B, -np.array([1.0, 1.0, 0.1]))
    np.testing.assert_allclose(u, [1.93, -2.93, -1.0], atol=5e-3)


@pytest.mark.parametrize("dt", [0.01, 0.1, 0.5])
def test_rk4_matches_exponential_decay_at_fixed_heading(dt: float) -> None:
    # psi stays 0 when r0 = 0 and no yaw force: nu(t) = nu_ss + (nu0 - nu_ss) exp(-M^-1 D t).
    model = VesselModel()
    tau = np.array([3.0, -2.0, 0.0])
    d = np.array([1.0, 1.0, 0.0])
    nu0 = np.array([0.4, -0.2, 0.0])
    nu_ss = np.linalg.solve(model.D, tau + d)
    eta, nu = np.zeros(3), nu0
    for _ in range(20):
        eta, nu = rk4_step(eta, nu, tau, d, model, dt, substeps=2)
    t = 20 * dt
    rate = np.diag(model.D) / np.diag(model.M)
    expected_nu = nu_ss + (nu0 - nu_ss) * np.exp(-rate * t)
    expected_x = nu_ss * t + (nu0 - nu_ss) * (1 - np.exp(-rate * t)) / rate
    np.testing.assert_allclose(nu, expected_nu, atol=1e-7)
    np.testing.assert_allclose(eta[:2], expected_x[:2], atol=1e-7)
    assert eta[2] == 0.0


def test_rk4_does_not_modify_its_inputs() -> None:
    eta, nu, tau = np.array([1.0, 2.0, 0.3]), np.array([0.1, 0.2, 0.05]), np.ones(3)
    copies = eta.copy(), nu.copy(), tau.copy()
    rk4_step(eta, nu, tau, np.zeros(3), VesselModel(), 0.1)
    for a, b in zip((eta, nu, tau), copies, strict=True):
        np.testing.assert_array_equal(a, b)


def test_saturate_clips_each_thruster_and_returns_a_new_array() -> None:
    u = np.array([5.0, -7.0, 0.5])
    out = saturate(u, [4.0, 4.0, 2.0])
    np.testing.assert_array_equal(out, [4.0, -4.0, 0.5])
    np.testing.assert_array_equal(u, [5.0, -7.0, 0.5])
    np.testing.assert_array_equal(saturate(u, [math.inf] * 3), u)


def test_plant_step_applies_its_own_limits_and_reports_applied_force() -> None:
    weak = tuple(
        Thruster(t.name, t.x, t.y, t.kind, lim)
        for t, lim in zip(CS2_THRUSTERS, [4.0, 4.0, 2.0], strict=True)
    )
    cfg = PlantConfig(thrusters=weak, environment=Weather(d=np.array([1.0, 1.0, 0.1])))
    step = plant_step(cfg, initial_state(PlantConfig(), [0, 0, 0]), [10.0, -10.0, 3.0], 0.0, 0.01)
    np.testing.assert_array_equal(step.u_applied, [4.0, -4.0, 2.0])
    np.testing.assert_allclose(step.tau_applied, PAPER_B @ [4.0, -4.0, 2.0])
    np.testing.assert_array_equal(step.d, [1.0, 1.0, 0.1])


@pytest.mark.parametrize(
    ("command", "match"),
    [([1.0, 2.0], "expected 3 forces"), ([1.0, float("nan"), 0.0], "must be finite")],
)
def test_plant_step_rejects_bad_commands(command: list[float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        plant_step(PlantConfig(), initial_state(PlantConfig(), [0, 0, 0]), command, 0.0, 0.01)


def test_a_scheduled_failure_stops_the_thruster_from_its_time_on() -> None:
    from dp_plant.params import failed_mask, failure_schedule

    schedule = failure_schedule(["2.0:bow", "none", "1.0:stern_port+stern_starboard"])
    assert schedule == ((1.0, ("stern_port", "stern_starboard")), (2.0, ("bow",)))
    cfg = PlantConfig(failures=((0.5, ("bow",)),))
    s = initial_state(cfg, [0.0, 0.0, 0.0])
    assert list(plant_step(cfg, s, [1.0, 1.0, 1.0], 0.4, 0.1).u_applied) == [1.0, 1.0, 1.0]
    assert list(plant_step(cfg, s, [1.0, 1.0, 1.0], 0.5, 0.1).u_applied) == [1.0, 1.0, 0.0]
    now = failed_mask(["stern_port"], cfg.thruster_names)
    assert list(plant_step(cfg, s, [1.0, 1.0, 1.0], 0.0, 0.1, failed=now).u_applied) == [0, 1, 1]
    with pytest.raises(ValueError, match=r"failed_thrusters: \['aft'\] are not thrusters"):
        failed_mask(["aft"], cfg.thruster_names)
    with pytest.raises(ValueError, match="expected 'AT_S:NAME"):
        failure_schedule(["soon:bow"])
