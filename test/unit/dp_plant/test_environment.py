"""Environment models against their defining properties (closed forms and long seeded runs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dp_common.frames import rotation
from dp_common.vessel import VesselModel
from dp_plant.environment import Bias, Current, Froude, Weather, Wind, gauss_markov
from dp_plant.plant import PlantConfig, initial_state, plant_step


def _bias_run(seed: int, steps: int, dt: float, bias: Bias) -> np.ndarray:
    weather = Weather(bias=bias)
    state = weather.initial(seed)
    out = np.zeros((steps, 3))
    for k in range(steps):
        sea, state = weather.step(state, k * dt, dt, np.zeros(3), np.zeros(3))
        out[k] = sea.force
    return out


def test_gauss_markov_bias_has_its_stationary_std_and_correlation_time() -> None:
    # 40 000 samples of dt = 1 s with T = 2 s: ~10 000 independent ones per axis
    sigma, T, dt = np.array([1.0, 2.0, 0.5]), 2.0, 1.0
    x = _bias_run(seed=3, steps=40_000, dt=dt, bias=Bias(sigma, T))
    np.testing.assert_allclose(x.std(axis=0), sigma, rtol=0.05)
    lag1 = np.array([np.corrcoef(x[:-1, i], x[1:, i])[0, 1] for i in range(3)])
    np.testing.assert_allclose(-dt / np.log(lag1), T, rtol=0.05)  # rho(dt) = exp(-dt / T)


def test_gauss_markov_statistics_do_not_depend_on_the_sample_time() -> None:
    # the exact step: 4000 chains from the stationary law, 200 steps of dt, for two dt
    rng = np.random.default_rng(0)
    sigma, T = 0.7, 5.0
    for dt in (0.01, 2.0):
        x = sigma * rng.standard_normal(4000)
        start = x.copy()
        for _ in range(200):
            x = gauss_markov(x, sigma, T, dt, rng.standard_normal(4000))
        assert x.std() == pytest.approx(sigma, rel=0.05)
        lag = 200 * dt
        assert np.corrcoef(start, x)[0, 1] == pytest.approx(math.exp(-lag / T), abs=0.04)


def test_a_seed_reproduces_the_weather_and_another_seed_changes_it() -> None:
    bias = Bias(np.array([0.3, 0.3, 0.03]), 50.0)
    a, b, c = (_bias_run(s, 200, 0.1, bias) for s in (7, 7, 8))
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3


def test_without_random_processes_the_force_is_exactly_d() -> None:
    d = np.array([1.0, 1.0, 0.1])
    weather = Weather(d=d)
    state = weather.initial(0)
    for k in range(3):
        sea, state = weather.step(state, k * 0.01, 0.01, np.zeros(3), np.zeros(3))
        np.testing.assert_array_equal(sea.force, d)
        assert sea.current is None


def test_an_uncontrolled_hull_drifts_with_a_steady_current() -> None:
    froude = Froude(70.0)
    current = Current(speed=0.5, direction=math.radians(30.0))  # 0.5 m/s full scale
    cfg = PlantConfig(environment=Weather(current=current, froude=froude))
    psi = math.radians(20.0)
    state = initial_state(cfg, [0.0, 0.0, psi])
    for k in range(3000):  # 300 s at 10 Hz, zero thrust: M/D time constants are <= 13 s
        state = plant_step(cfg, state, np.zeros(3), 0.1 * k, 0.1).state
    v_c = froude.speed(0.5) * np.array([math.cos(math.radians(30)), math.sin(math.radians(30))])
    nu_r = state.nu - rotation(psi).T @ np.array([*v_c, 0.0])
    np.testing.assert_allclose(nu_r, 0.0, atol=1e-9)  # nu_r -> 0: it moves with the water
    np.testing.assert_allclose((rotation(psi) @ state.nu)[:2], v_c, atol=1e-9)


def test_current_load_on_a_hull_at_rest_is_the_damping_of_the_relative_velocity() -> None:
    model = VesselModel()
    current = Current(speed=0.7, direction=math.radians(90.0))  # towards east
    cfg = PlantConfig(model=model, environment=Weather(current=current))
    step = plant_step(cfg, initial_state(cfg, [0.0, 0.0, 0.0]), np.zeros(3), 0.0, 0.01)
    v = Froude().speed(0.7)
    np.testing.assert_allclose(step.d, model.D @ [0.0, v, 0.0], atol=1e-15)  # D R^T v_c


@pytest.mark.parametrize("gamma_deg", [0, 45, 90, 135, 180, 225, 270, 315])
def test_wind_load_is_the_coefficient_formula_at_the_relative_angle(gamma_deg: int) -> None:
    wind = Wind(speed=20.0, c_x=0.6, c_y=0.85, c_n=0.12)
    froude = Froude(70.0)
    gamma = math.radians(gamma_deg)
    # at rest heading north, wind blowing towards pi - gamma comes in at angle gamma (0: ahead)
    towards = math.pi - gamma
    load = Wind(**{**wind.__dict__, "direction": towards}).load(
        froude.speed(20.0), 0.0, np.zeros(3), froude
    )
    q = 0.5 * 1.226 * froude.speed(20.0) ** 2
    a_f, a_l, length = 300.0 / 70**2, 900.0 / 70**2, 87.85 / 70
    expected = [
        -0.6 * math.cos(gamma) * q * a_f,
        0.85 * math.sin(gamma) * q * a_l,
        0.12 * math.sin(2 * gamma) * q * a_l * length,
    ]
    np.testing.assert_allclose(load, expected, rtol=1e-12, atol=1e-15)


def test_wind_signs_head_wind_pushes_aft_beam_wind_from_starboard_pushes_to_port() -> None:
    froude, v = Froude(70.0), Froude(70.0).speed(20.0)
    head = Wind(speed=20.0, direction=math.pi).load(v, 0.0, np.zeros(3), froude)
    from_starboard = Wind(speed=20.0, direction=-math.pi / 2).load(v, 0.0, np.zeros(3), froude)
    assert head[0] < 0 and abs(head[1]) < 1e-15
    assert from_starboard[1] < 0 and abs(from_starboard[0]) < 1e-15


def test_froude_scaling_of_a_1_to_70_model() -> None:
    f = Froude(70.0)
    assert f.length(87.85) == pytest.approx(1.255)
    assert f.speed(math.sqrt(70.0)) == pytest.approx(1.0)
    assert f.time(70.0) == pytest.approx(math.sqrt(70.0))
    assert f.area(4900.0) == pytest.approx(1.0)
    # a force 1/2 rho V^2 A scales as 1/70^3
    assert 0.5 * f.speed(10.0) ** 2 * f.area(100.0) == pytest.approx(0.5 * 100 * 100 / 70**3)


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: Bias(np.array([-1.0, 0.0, 0.0])), r"bias.sigma must be >= 0"),
        (lambda: Bias(T=0.0), r"bias.time_constant_s must be > 0"),
        (lambda: Current(speed=-0.1), r"current.speed_mps must be >= 0"),
        (lambda: Current(speed=1.0, max_speed=0.5), r"current.max_speed_mps must be >= the mean"),
        (lambda: Wind(frontal_area=0.0), r"wind.frontal_area must be > 0"),
        (lambda: Froude(0.0), r"environment.scale must be > 0"),
    ],
)
def test_bad_environment_values_are_refused_naming_them(build, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        build()
