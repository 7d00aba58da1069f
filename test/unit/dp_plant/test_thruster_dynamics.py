"""Thruster dynamics (dp_plant/thruster_dynamics.py) against their closed forms, and a plant
whose thrusters lag and turn."""

from __future__ import annotations

import math

import numpy as np

from dp_common.thrusters import Thruster, thrust_matrix
from dp_common.vessel import VesselModel
from dp_hil.sim.ensemble import stack
from dp_plant.plant import PlantConfig, initial_state, plant_step
from dp_plant.thruster_dynamics import Actuators, ThrusterModel, initial_actuators, settle


def _run(thruster: Thruster, thrust: float, angle: float, steps: int, h: float) -> Actuators:
    model = ThrusterModel.of((thruster,))
    a = initial_actuators((thruster,))
    for _ in range(steps):
        a = settle(model, a, [thrust], [angle], [False], h)
    return a


def test_a_lagging_thruster_follows_the_first_order_response_exactly() -> None:
    t = Thruster("p", -1.0, 0.0, "fixed", 10.0, time_constant_s=0.5)
    for steps in (1, 10, 100):
        a = _run(t, 4.0, 0.0, steps, 0.01)
        assert math.isclose(a.thrust[0], 4.0 * (1.0 - math.exp(-steps * 0.01 / 0.5)), rel_tol=1e-12)


def test_a_rate_limited_thruster_ramps_then_holds_and_saturates_at_its_limit() -> None:
    t = Thruster("p", -1.0, 0.0, "fixed", 3.0, max_astern_N=1.0, rate_limit_N_s=2.0)
    assert math.isclose(_run(t, 10.0, 0.0, 50, 0.01).thrust[0], 1.0)  # 0.5 s at 2 N/s
    assert _run(t, 10.0, 0.0, 500, 0.01).thrust[0] == 3.0  # the ahead limit
    assert _run(t, -10.0, 0.0, 500, 0.01).thrust[0] == -1.0  # the astern limit


def test_an_azimuth_turns_at_its_slew_rate_within_its_range() -> None:
    t = Thruster("az", 0.0, 0.0, "azimuth", 1.0, slew_rate=2.0, angle_range=(-1.0, 1.0))
    assert math.isclose(_run(t, 0.0, 3.0, 25, 0.01).angle[0], 0.5)  # 0.25 s at 2 rad/s
    assert math.isclose(_run(t, 0.0, 3.0, 200, 0.01).angle[0], 1.0)  # held at its range
    fixed = Thruster("bow", 1.0, 0.0, "tunnel", 1.0)
    assert _run(fixed, 0.0, 0.0, 10, 0.01).angle[0] == math.pi / 2  # a tunnel never turns


def test_a_failed_thruster_gives_nothing_at_once_and_stays_where_it_is() -> None:
    t = Thruster("az", 0.0, 0.0, "azimuth", 1.0, slew_rate=1.0)
    model = ThrusterModel.of((t,))
    a = Actuators(np.array([0.8]), np.array([0.3]), np.array([False]))
    a = settle(model, a, [1.0], [1.0], [True], 0.01)
    assert a.thrust[0] == 0.0 and a.angle[0] == 0.3 and bool(a.failed[0])


LAYOUT = (
    Thruster("bow", 1.0, 0.0, "tunnel", 2.0),
    Thruster("az_p", -1.0, -0.2, "azimuth", 2.0, slew_rate=1.0, time_constant_s=0.2),
    Thruster("az_s", -1.0, 0.2, "azimuth", 2.0, slew_rate=1.0, time_constant_s=0.2),
)


def test_the_vessel_feels_the_lag_and_the_angles_it_was_given() -> None:
    cfg = PlantConfig(VesselModel(), LAYOUT)
    state = initial_state(cfg, [0.0, 0.0, 0.0])
    step = plant_step(cfg, state, [0.0, 1.0, 1.0], 0.0, 0.1, angles=[0.0, 0.05, 0.05])
    a = step.state.actuators
    assert a is not None
    np.testing.assert_allclose(a.angle, [math.pi / 2, 0.05, 0.05])  # 0.1 s at 1 rad/s
    np.testing.assert_allclose(a.thrust, [0.0, *(2 * [1.0 - math.exp(-0.1 / 0.2)])])
    np.testing.assert_array_equal(step.u_applied, a.thrust)
    # the period's force is the sub-steps' mean: less than at its end (the thrust still rises)
    at_end = thrust_matrix(LAYOUT, a.angle) @ a.thrust
    assert 0.0 < step.tau_applied[0] < at_end[0]


def test_instant_thrusters_at_fixed_angles_are_the_plant_without_dynamics() -> None:
    """An azimuth that turns and responds at once, held at 0.3 rad, is a fixed thruster there."""
    turning = (LAYOUT[0], Thruster("az", -1.0, 0.1, "azimuth", 5.0, angle=0.3))
    fixed = (LAYOUT[0], Thruster("az", -1.0, 0.1, "fixed", 5.0, angle=0.3))
    a, b = PlantConfig(thrusters=turning), PlantConfig(thrusters=fixed)
    sa, sb = initial_state(a, [1.0, 2.0, 0.1]), initial_state(b, [1.0, 2.0, 0.1])
    for k in range(20):
        u = [0.3 * math.sin(k), 2.0 * math.cos(k)]
        sa = plant_step(a, sa, u, 0.05 * k, 0.05, angles=[0.0, 0.3]).state
        sb = plant_step(b, sb, u, 0.05 * k, 0.05).state
    np.testing.assert_allclose(sa.eta, sb.eta, atol=1e-12)
    np.testing.assert_allclose(sa.nu, sb.nu, atol=1e-12)


def test_a_batch_of_lagging_vessels_is_each_vessel_alone() -> None:
    cfg = PlantConfig(VesselModel(), LAYOUT)
    one = [initial_state(cfg, [0.0, 0.0, 0.0]), initial_state(cfg, [1.0, -1.0, 0.2])]
    batch = stack(one, "state", share=False)  # the ensemble's batch of these two
    assert batch.actuators.thrust.shape == (2, 3)
    commands = np.array([[0.5, 1.0, 1.5], [-0.5, 2.0, 0.1]])
    angles = np.array([[0.0, 0.2, -0.1], [0.0, -0.3, 0.4]])
    for k in range(10):
        one = [
            plant_step(cfg, s, commands[i], 0.1 * k, 0.1, angles=angles[i]).state
            for i, s in enumerate(one)
        ]
        batch = plant_step(cfg, batch, commands, 0.1 * k, 0.1, angles=angles).state
    for i, s in enumerate(one):
        np.testing.assert_allclose(batch.eta[i], s.eta, atol=1e-12)
        assert batch.actuators is not None and s.actuators is not None
        np.testing.assert_allclose(batch.actuators.angle[i], s.actuators.angle, atol=1e-15)
