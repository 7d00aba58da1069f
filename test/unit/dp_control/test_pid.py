"""The PID baseline: pole-placement gains in closed form, integral action, anti-windup."""

from __future__ import annotations

import numpy as np
import pytest

from dp_common.vessel import VesselModel
from dp_control.pid import PidConfig
from dp_hil.scenario.scenario import merged, read_scenario_data, scenario_from_dict
from dp_hil.sim.closed_loop import simulate
from dp_hil.sim.metrics import compute_metrics
from test.paths import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"


@pytest.mark.parametrize("omega", [[0.2, 0.2, 0.3], [0.5, 0.4, 1.0]])
def test_gains_place_a_triple_pole_at_minus_omega_per_dof(omega: list[float]) -> None:
    cfg = PidConfig(np.array(omega), model=VesselModel())
    m, d = np.diag(cfg.model.M), np.diag(cfg.model.D)
    for i in range(3):
        # m s^3 + (d + kd) s^2 + kp s + ki = 0
        roots = np.roots([m[i], d[i] + cfg.Kd[i], cfg.Kp[i], cfg.Ki[i]])
        np.testing.assert_allclose(roots, -omega[i], atol=1e-4 * omega[i])


def test_integral_action_removes_the_steady_offset_without_an_observer() -> None:
    data = merged(
        read_scenario_data(PAPER),
        {"control_law": "pid", "observer": "none", "duration_s": 150.0},
    )
    scn = scenario_from_dict(data)
    m = compute_metrics(simulate(scn), scn.eta_d)
    assert m["final_position_error_m"] < 1e-3 and m["final_heading_error_deg"] < 0.05
    # the backstepping law without observer keeps |d| / (K1 K2) = 0.1 m (test_closed_loop)


def test_anti_windup_caps_the_integral_term_at_the_limit() -> None:
    limit = np.array([2.0, 3.0, 0.5])
    cfg = PidConfig(integral_limit=limit)
    z = None
    for _ in range(5000):  # a large error held for 50 s: the integral would grow without bound
        _tau, _, z = cfg.force(
            z,
            0.01,
            [10.0, -10.0, 1.0],
            np.zeros(3),
            np.zeros(3),
            np.zeros(3),
            np.zeros(3),
            np.zeros(3),
        )
    np.testing.assert_allclose(np.abs(cfg.Ki * z), limit, rtol=1e-12)


def test_bandwidth_below_the_open_loop_damping_is_refused() -> None:
    with pytest.raises(ValueError, match=r"pid.omega must be >= d / \(3 m\)"):
        PidConfig(np.array([0.01, 0.2, 0.3]))
