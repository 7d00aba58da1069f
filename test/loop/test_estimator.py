"""The state estimator (passive observer, Fossen & Strand 1999) against closed-form properties."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dp_common.frames import rotation
from dp_hil.scenario.scenario import merged, read_scenario_data, scenario_from_dict
from dp_hil.sim.closed_loop import simulate
from dp_observer.driver import navigate
from dp_observer.estimator import EstimatorConfig, initial_state, step, transfer
from dp_plant.environment import PART_NAMES

PASSIVE = EstimatorConfig(kind="passive", wave_period=1.0)


def _amplitude(cfg: EstimatorConfig, omega: float, dt: float = 0.01, periods: int = 60) -> float:
    """|eta_hat_x| / |y_x| of the discrete observer driven by y_x = sin(omega t) (tau = 0)."""
    n = int(periods * 2 * math.pi / omega / dt)
    t = np.arange(n) * dt
    state = initial_state(cfg, np.zeros(3))
    out = np.zeros(n)
    for k in range(1, n):
        y = np.array([math.sin(omega * t[k]), 0.0, 0.0])
        state = step(cfg, state, np.zeros(3), dt, y)
        out[k] = state.x[6]
    tail = out[n // 2 :]
    return float((tail.max() - tail.min()) / 2.0)


@pytest.mark.parametrize(
    ("omega", "dt", "periods"), [(0.3, 0.05, 12), (2 * math.pi, 0.01, 30), (20.0, 0.01, 60)]
)
def test_discrete_observer_has_the_linearised_frequency_response(
    omega: float, dt: float, periods: int
) -> None:
    """At low frequency eta_hat follows y (|H| -> 1), at w0 the notch removes the wave motion,
    above the cut-off the low pass: the RK4-discretised observer's amplitude is the closed-form
    |H(j omega)| of its linearisation within 3 %."""
    amplitude = _amplitude(PASSIVE, omega, dt, periods)
    assert amplitude == pytest.approx(transfer(PASSIVE, omega)[0], rel=0.03)


def test_notch_depth_is_lambda_over_zeta_times_the_low_pass() -> None:
    """With the low-frequency loop slow (K3, K4 -> 0), |H(j w0)| = (lambda / zeta_n) w_c /
    |j w0 + w_c| (Fossen & Strand 1999)."""
    cfg = EstimatorConfig(kind="passive", wave_period=1.2, bandwidth=1e-3)
    w0, wc = cfg.omega0, cfg.cutoff_ratio * cfg.omega0
    expected = (cfg.wave_damping / cfg.notch_damping) * wc / abs(1j * w0 + wc)
    np.testing.assert_allclose(transfer(cfg, w0), expected, rtol=0.02)
    no_filter = EstimatorConfig(kind="passive", wave_period=1.2, bandwidth=1e-3, wave_filter=False)
    assert transfer(no_filter, w0)[0] > 5 * transfer(cfg, w0)[0]


def test_equilibrium_is_the_measurement_at_rest_with_the_bias_balancing_the_thrust() -> None:
    """Constant y and tau, a bias that does not decay (T -> inf): eta_hat -> y, nu_hat -> 0,
    b_hat -> -R(psi) tau (the bias holds the thrust, as M nu_dot = -D nu + R^T b + tau = 0
    requires)."""
    y, tau = np.array([1.0, -0.5, 0.5]), np.array([0.3, -0.2, 0.05])
    cfg = EstimatorConfig(kind="passive", wave_period=1.0, bandwidth=0.5, bias_T=1e12)
    state = initial_state(cfg, [0.9, -0.4, 0.45])
    for _ in range(12_000):
        state = step(cfg, state, tau, 0.05, y)
    np.testing.assert_allclose(state.x[6:9], y, atol=1e-9)
    np.testing.assert_allclose(state.x[12:15], 0.0, atol=1e-9)
    np.testing.assert_allclose(state.x[9:12], -rotation(0.5) @ tau, atol=1e-8)


def test_passthrough_is_the_measurement_held_between_fixes() -> None:
    cfg = EstimatorConfig()  # passthrough
    y, nu = np.array([1.0, 2.0, 0.1]), np.array([0.1, 0.0, 0.0])
    eta0, nu0, track = navigate(cfg, None, y, nu)
    assert eta0 is y and nu0 is nu
    eta1, nu1, _ = navigate(cfg, track, None, None, np.zeros(3), 0.01)
    assert eta1 is y and nu1 is nu


SEA = read_scenario_data("config/scenarios/sea_moderate.yaml")


def _run(overrides: dict, duration_s: float):
    data = merged(SEA, {"duration_s": duration_s, **overrides})
    return simulate(scenario_from_dict(data))


def test_with_noisy_sensors_the_estimate_is_closer_to_the_truth_than_the_measurement() -> None:
    sigma = 0.005
    tr = _run({"waves": {"hs_m": 0.0}, "sensors": {"position_noise_m": sigma}}, 40.0)
    half = len(tr.t) // 2
    err = tr.eta_hat[half:, :2] - tr.eta[half:, :2]
    rms = np.sqrt(np.mean(err**2, axis=0))
    assert np.all(rms < sigma), rms  # below the raw noise on each axis


def test_wave_filtering_cuts_the_wave_frequency_thrust_at_no_worse_position() -> None:
    def figures(tr) -> tuple[float, float]:
        half = len(tr.tau_applied) // 2
        u = tr.u_applied[half:]
        thrust_std = float(np.sqrt(np.mean(np.sum((u - u.mean(axis=0)) ** 2, axis=1))))
        motion = tr.environment[half:, [PART_NAMES.index(f"waves.{a}") for a in ("x_m", "y_m")]]
        low_frequency = tr.eta[half:-1, :2] - motion
        return thrust_std, float(np.sqrt(np.mean(np.sum(low_frequency**2, axis=1))))

    filtered = figures(_run({}, 60.0))
    unfiltered = figures(_run({"estimator": {"wave_filter": False}}, 60.0))
    assert filtered[0] < 0.75 * unfiltered[0]
    assert filtered[1] < 1.2 * unfiltered[1]


def test_a_velocity_sensor_sharpens_the_velocity_estimate() -> None:
    """DVL-like u, v and a gyro's r injected with K5 = M diag(velocity_gain): nu_hat closer to
    nu than from position fixes alone."""

    def nu_error(sensors: dict) -> float:
        tr = _run({"sensors": sensors}, 30.0)
        half = len(tr.t) // 2
        return float(np.sqrt(np.mean((tr.nu_hat[half:] - tr.nu[half:]) ** 2)))

    without = nu_error({"velocity": False})
    with_dvl = nu_error({"velocity": True, "velocity_noise": [0.001, 0.001, 0.05]})
    assert with_dvl < 0.8 * without, (with_dvl, without)
