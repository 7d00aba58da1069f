"""The Foxglove scene's thrust arrows: at each thruster, along the force it gives the hull."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("foxglove")

from dp_common.thrusters import CS2_THRUSTERS, Thruster
from dp_hil.viz.scene import arrow_heading, scene


def test_an_azimuths_arrow_points_along_its_commanded_angle() -> None:
    az = Thruster("az", -1.0, 0.2, "azimuth", 1.5)
    assert arrow_heading(az, 1.0, 0.7) == pytest.approx(0.7)
    assert arrow_heading(az, -1.0, 0.7) == pytest.approx(0.7 + math.pi)  # pushing astern
    assert arrow_heading(az, 1.0) == 0.0  # no angle known yet: where it starts


def test_cyberships_arrows_keep_their_lines_and_the_scene_draws_any_layout() -> None:
    stern, _, bow = CS2_THRUSTERS
    assert arrow_heading(stern, 1.0) == 0.0 and arrow_heading(bow, 1.0) == math.pi / 2
    six = [Thruster(f"t{i}", 0.1 * i, 0.0, "azimuth", 1.5) for i in range(6)]
    update = scene(0, (0.0, 0.0, 0.0), [(0.0, 0.0), (1.0, 1.0)], {"t1": 1.0}, six, {"t1": 0.3})
    assert len(update.encode()) > 0
