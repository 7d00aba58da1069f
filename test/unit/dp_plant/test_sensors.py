"""The sensors against their definition: noise std, bias, rate and dropouts are the scenario's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dp_common.validation import samples_per_measurement
from dp_hil.scenario.scenario import load_scenario, scenario_from_dict
from dp_plant.sensors import SensorConfig, measure

ETA, NU = np.array([1.0, -2.0, 0.3]), np.array([0.1, 0.0, 0.01])


def _samples(cfg: SensorConfig, n: int, seed: int = 3) -> list:
    return [measure(cfg, seed, k, ETA, NU) for k in range(n)]


def test_measured_noise_std_bias_and_rate_are_the_scenarios() -> None:
    scn = scenario_from_dict(
        {
            "duration_s": 1.0,
            "sensors": {
                "rate_hz": 20.0,
                "position_noise_m": 0.01,
                "heading_noise_deg": 0.5,
                "position_bias_m": [0.02, -0.01],
                "heading_bias_deg": 1.0,
                "dropout_probability": 0.1,
            },
        }
    )
    cfg = scn.plant.sensors
    assert cfg.every == 5 and not cfg.velocity  # 100 Hz plant, 20 Hz sensor; no DVL unless asked
    n = 100_000
    samples = _samples(cfg, n)
    fixes = [(k, m.eta) for k, m in enumerate(samples) if m.eta is not None]
    assert all(k % 5 == 0 for k, _ in fixes)
    assert len(fixes) / (n / 5) == pytest.approx(0.9, abs=0.01)  # 10 % dropouts
    assert all(m.nu is None for m in samples)
    y = np.array([e for _, e in fixes])
    err = y - ETA
    four_sigma = 4.0 * np.array([0.01, 0.01, math.radians(0.5)]) / math.sqrt(len(y))
    assert np.all(np.abs(err.mean(axis=0) - [0.02, -0.01, math.radians(1.0)]) < four_sigma)
    np.testing.assert_allclose(
        err.std(axis=0), [0.01, 0.01, math.radians(0.5)], rtol=0.05
    )  # measured std equals the scenario's within 5 %


def test_a_velocity_sensor_only_when_asked_with_its_noise() -> None:
    cfg = SensorConfig(ideal=False, velocity=True, velocity_std=np.array([0.01, 0.02, 0.001]))
    v = np.array([m.nu for m in _samples(cfg, 20_000)])
    np.testing.assert_allclose(v.std(axis=0), cfg.velocity_std, rtol=0.05)


def test_ideal_sensors_are_the_truth_itself_and_the_first_fix_never_drops() -> None:
    m = measure(SensorConfig(), 0, 7, ETA, NU)
    assert m.eta is ETA and m.nu is NU
    cfg = SensorConfig(ideal=False, dropout=0.95, noise_std=np.full(3, 0.1))
    assert all(measure(cfg, seed, 0, ETA, NU).eta is not None for seed in range(50))


def test_seeded_sensors_repeat_and_another_seed_differs() -> None:
    cfg = SensorConfig(ideal=False, noise_std=np.array([0.01, 0.01, 0.01]))
    a, b, c = (measure(cfg, s, 11, ETA, NU).eta for s in (1, 1, 2))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_a_sensor_rate_that_does_not_divide_the_plant_rate_is_refused() -> None:
    assert samples_per_measurement(100.0, 0.0) == 1
    with pytest.raises(ValueError, match=r"sensors\.rate_hz 30 must divide rate_hz 100"):
        samples_per_measurement(100.0, 30.0)
    with pytest.raises(ValueError, match=r"sensors\.rate_hz"):
        scenario_from_dict({"duration_s": 1.0, "sensors": {"rate_hz": 300.0}})


def test_the_sea_state_scenarios_load_with_measured_sensors() -> None:
    for name in ("sea_calm", "sea_moderate", "sea_rough"):
        scn = load_scenario(f"config/scenarios/{name}.yaml")
        assert not scn.plant.sensors.ideal and scn.observer.estimator.kind == "passive"
        assert scn.plant.config.environment.waves.on
