"""Thruster kinds, their columns of B at any angle, the extended configuration, the checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dp_common.thrusters import (
    CS2_THRUSTERS,
    Kind,
    Thruster,
    configuration_rank,
    extended_matrix,
    in_sector,
    saturate,
    thrust_matrix,
    wrap,
)


def test_cyberships_thrusters_give_the_papers_B_exactly() -> None:
    expected = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.075, -0.075, 0.465]])
    np.testing.assert_array_equal(thrust_matrix(CS2_THRUSTERS), expected)
    assert [t.kind for t in CS2_THRUSTERS] == [Kind.FIXED, Kind.FIXED, Kind.TUNNEL]
    # no azimuth: the extended configuration is B itself
    np.testing.assert_array_equal(extended_matrix(CS2_THRUSTERS), expected)


@pytest.mark.parametrize("angle", [0.0, 0.3, -1.2, 2.9, math.pi])
def test_a_column_is_the_force_and_moment_of_a_unit_thrust_along_the_angle(angle: float) -> None:
    t = Thruster("az", 1.2, -0.4, "azimuth", 2.0)
    fx, fy = math.cos(angle), math.sin(angle)
    np.testing.assert_allclose(t.column(angle), [fx, fy, 1.2 * fy - (-0.4) * fx], atol=1e-15)


def test_an_azimuths_extended_columns_give_its_force_at_any_angle() -> None:
    """B(alpha) u = B_e f with f = u (cos alpha, sin alpha): the extended form is exact."""
    layout = (
        Thruster("tunnel", 0.9, 0.0, "tunnel", 1.0),
        Thruster("az_p", -1.0, -0.2, "azimuth", 1.5),
        Thruster("az_s", -1.0, 0.2, "azimuth", 1.5),
    )
    rng = np.random.default_rng(3)
    for _ in range(20):
        angles = [math.pi / 2, *rng.uniform(-math.pi, math.pi, 2)]
        u = rng.uniform(-1.0, 1.0, 3)
        f = [u[0], u[1] * math.cos(angles[1]), u[1] * math.sin(angles[1])]
        f += [u[2] * math.cos(angles[2]), u[2] * math.sin(angles[2])]
        np.testing.assert_allclose(
            thrust_matrix(layout, angles) @ u, extended_matrix(layout) @ f, atol=1e-14
        )
    assert configuration_rank(layout) == 3


def test_limits_ahead_and_astern_saturate_each_side() -> None:
    prop = Thruster("main", -1.0, 0.0, "fixed", 10.0, max_astern_N=6.0)
    assert (prop.max_thrust_N, prop.astern_N) == (10.0, 6.0)
    np.testing.assert_array_equal(saturate([12.0, -9.0, 3.0], [10.0] * 3, [6.0] * 3), [10, -6, 3])
    assert Thruster("tunnel", 1.0, 0.0, "tunnel", 4.0).astern_N == 4.0  # same both ways


def test_sectors_run_clockwise_from_their_start_across_pi() -> None:
    assert in_sector(math.radians(175), (math.radians(170), math.radians(-170)))
    assert in_sector(math.radians(-175), (math.radians(170), math.radians(-170)))
    assert not in_sector(0.0, (math.radians(170), math.radians(-170)))
    assert wrap(3 * math.pi) == -math.pi


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"slew_rate": 0.0}, "slew_rate must be > 0"),
        ({"slew_rate": -1.0}, "slew_rate must be > 0"),
        (
            {"forbidden": ((1.0, 2.0), (1.5, 2.5))},
            r"forbidden sectors 0 and 1 overlap",
        ),
        ({"forbidden": ((-0.5, 0.5),)}, "angle 0.0 is in its forbidden sector"),
        ({"angle_range": (0.5, -0.5)}, "angle_range must be \\(min, max\\) with min < max"),
        ({"angle_range": (0.5, 1.0)}, "angle 0.0 is outside its angle_range"),
        ({"max_astern_N": -1.0}, "max_astern_N must be >= 0"),
        ({"time_constant_s": -0.1}, "time_constant_s must be >= 0"),
        ({"rate_limit_N_s": 0.0}, "rate_limit_N_s must be > 0"),
    ],
)
def test_a_bad_azimuth_is_refused_naming_the_key(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Thruster("az", 0.0, 0.0, "azimuth", 1.0, **kwargs)


def test_azimuth_keys_on_a_fixed_thruster_are_refused() -> None:
    with pytest.raises(ValueError, match="slew_rate is for an azimuth, not a tunnel thruster"):
        Thruster("bow", 1.0, 0.0, "tunnel", 1.0, slew_rate=1.0)


def test_allowed_angles_respect_range_and_sectors() -> None:
    az = Thruster("az", 0.0, 0.0, "azimuth", 1.0, angle_range=(-1.0, 1.0), forbidden=((0.4, 0.6),))
    assert az.allowed(0.0) and az.allowed(0.9)
    assert not az.allowed(0.5) and not az.allowed(1.1)


def test_a_layout_that_cannot_turn_the_vessel_has_rank_below_3() -> None:
    two_props = (Thruster("p", -1.0, 0.0, "fixed", 1.0), Thruster("t", 1.0, 0.0, "fixed", 1.0))
    assert configuration_rank(two_props) < 3
    one_azimuth = (Thruster("az", -1.0, 0.0, "azimuth", 1.0),)
    assert configuration_rank(one_azimuth) == 2
