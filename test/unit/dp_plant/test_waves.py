"""The wave model against its defining properties: the realised spectrum is the target's, the
drift's mean is Newman's, Froude scaling, and the first-order motion's geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dp_hil.analysis.spectra import peak_period, significant_height, welch
from dp_plant.environment import Froude, Waves, Weather, jonswap

SCALE = 70.0


def _realised(waves: Waves, seed: int, duration_s: float = 4000.0, fs: float = 20.0):
    """Welch segments of ~10 peak periods: coarser than the components' spacing, so the
    estimate is the spectrum's, not the realisation's lines."""
    field = waves.field(seed, Froude(SCALE))
    t = np.arange(0.0, duration_s, 1.0 / fs)
    segment = 10.0 * waves.tp / math.sqrt(SCALE)
    return field, welch(field.elevation(t), fs, nperseg=round(segment * fs))


@pytest.mark.parametrize(
    ("hs", "tp", "gamma", "seed"),
    [(2.5, 9.0, 3.3, 1), (4.5, 11.0, 3.3, 2), (1.0, 7.0, 1.0, 3), (6.0, 12.0, 2.0, 4)],
)
def test_generated_sea_matches_the_target_hs_and_tp_within_5_percent(
    hs: float, tp: float, gamma: float, seed: int
) -> None:
    """Welch estimate of a long seeded elevation record at model scale: Hs and Tp are the
    full-scale sea state's, Froude-scaled (Hs / 70, Tp / sqrt 70), within 5 %."""
    _, (omega, s) = _realised(Waves(hs=hs, tp=tp, gamma=gamma), seed)
    assert significant_height(omega, s) == pytest.approx(hs / SCALE, rel=0.05)
    assert peak_period(omega, s) == pytest.approx(tp / math.sqrt(SCALE), rel=0.05)


def test_the_jonswap_level_gives_m0_of_hs_squared_over_16() -> None:
    for gamma in (1.0, 3.3, 7.0):
        w = np.linspace(0.05, 10.0, 200_000)
        m0 = np.trapezoid(jonswap(w, 3.0, 10.0, gamma), w)
        assert 4.0 * math.sqrt(m0) == pytest.approx(3.0, rel=0.01)


def test_mean_drift_is_newmans_and_the_slow_drift_averages_to_it() -> None:
    waves = Waves(hs=3.0, tp=10.0, direction=math.radians(60.0))
    field = waves.field(5, Froude(SCALE))
    m0 = 0.5 * float(np.sum(field.amplitude**2))
    b = waves.direction  # heading 0
    expected = (
        1025.0
        * 9.81
        * m0
        * np.array(
            [
                waves.c_x * field.beam * math.cos(b),
                waves.c_y * field.length * math.sin(b),
                waves.c_n * field.length**2 * math.sin(2 * b),
            ]
        )
    )
    np.testing.assert_allclose(field.mean_drift(0.0), expected, rtol=1e-12)
    t = np.arange(0.0, 3000.0, 0.05)
    series = np.array([field.drift(float(tt), 0.0) for tt in t])
    np.testing.assert_allclose(series.mean(axis=0), expected, rtol=0.05)
    assert series[:, 1].std() > 0.2 * expected[1]  # it varies slowly, it is not a constant


def test_head_waves_give_no_yaw_motion_and_surge_along_the_wave_direction() -> None:
    field = Waves(hs=2.0, tp=9.0, direction=0.0).field(1, Froude(SCALE))
    motion = np.array([field.motion(float(t), 0.0) for t in np.arange(0.0, 200.0, 0.05)])
    assert np.max(np.abs(motion[:, 1])) < 1e-15 and np.max(np.abs(motion[:, 2])) < 1e-15
    assert motion[:, 0].std() > 1e-3  # mm-scale surge motion of the model


def test_a_sea_state_outside_the_models_range_and_negative_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match=r"waves.hs_m must be in \[0, 14"):
        Waves(hs=20.0)
    with pytest.raises(ValueError, match=r"waves\.tp_s"):
        Waves(hs=2.0, tp=-9.0)
    with pytest.raises(ValueError, match=r"waves\.drift_c_y"):
        Waves(hs=2.0, c_y=-0.1)


def test_waves_off_is_no_field_and_no_motion() -> None:
    weather = Weather()
    state = weather.initial(0)
    assert state.parts[-1] is None and weather.motion(state, 1.0, 0.0) is None
