"""A run whose vessel leaves every plausible state fails with the reason (dp_plant.plausibility),
and the environment's parameters have plausibility ranges (issue 22, cases 6 and 9)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from dp_hil.scenario.scenario import merged, read_scenario_data, scenario_from_dict
from dp_hil.sim.closed_loop import simulate
from dp_hil.sim.ensemble import simulate_ensemble
from dp_plant.plausibility import ImplausibleRun, Plausible, implausible
from test.paths import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"


def _step(eta: list[float], nu: list[float], u: list[float] | None = None) -> SimpleNamespace:
    state = SimpleNamespace(eta=np.array(eta), nu=np.array(nu))
    return SimpleNamespace(state=state, u_applied=np.array(u or [0.0] * 3), d=np.zeros(3))


@pytest.mark.parametrize(
    ("eta", "nu", "u", "says"),
    [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], None, ""),
        ([600.0, 900.0, 0.0], [0.0, 0.0, 0.0], None, "from its start 1082 beyond 1000 m"),
        ([0.0, 0.0, 0.0], [40.0, 40.0, 0.0], None, "speed 56.57 beyond 50 m/s"),
        ([0.0, 0.0, 0.0], [0.0, 0.0, 7.0], None, "yaw rate 401.1 beyond 360 deg/s"),
        ([1.2e300, 0.0, 0.0], [0.0, 0.0, 0.0], None, "from its start 1.2e+300"),
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], "non-finite applied thrust"),
    ],
)
def test_each_bound_names_itself(eta: list[float], nu: list[float], u: Any, says: str) -> None:
    reason = implausible(Plausible(), np.zeros(3), _step(eta, nu, u))
    assert (says in reason) if says else reason == ""


def _scenario(**sections: object) -> object:
    return scenario_from_dict(merged(read_scenario_data(PAPER), sections), "paper")


def test_the_in_process_loop_fails_when_the_vessel_leaves_its_bound() -> None:
    """The paper's vessel moves 7 m to its setpoint: with a 1 m bound the run is a failure."""
    scn = _scenario(plausible={"max_distance_m": 1.0}, duration_s=10.0)
    with pytest.raises(ImplausibleRun, match=r"at t = \d+\.\d+ s: from its start 1\.0\d* beyond"):
        simulate(scn)  # type: ignore[arg-type]
    with pytest.raises(ImplausibleRun, match=r"\(member 0\)"):
        simulate_ensemble([scn])  # type: ignore[list-item]


@pytest.mark.parametrize(
    ("sections", "says"),
    [
        ({"disturbance": {"d": [1e300, 1.0, 0.1]}}, "disturbance.d = .* is not a sea"),
        ({"bias": {"sigma": [300.0, 0.0, 0.0]}}, "bias.sigma = .* is not a sea"),
        ({"wind": {"speed_mps": 200.0}}, "wind.speed_mps must be <= 80 m/s"),
        ({"current": {"speed_mps": 30.0}}, "current.speed_mps must be <= 10 m/s"),
        ({"wind": {"c_y": 50.0}}, "wind.c_y must be <= 5"),
        ({"vessel": {"M": ["heavy", 33.8, 2.76]}}, "vessel.M: expected numbers, got"),
        ({"plausible": {"max_distance_m": 0.0}}, "plausible.max_distance_m must be"),
    ],
)
def test_an_implausible_environment_or_vessel_is_refused_naming_the_key(
    sections: dict[str, object], says: str
) -> None:
    with pytest.raises(ValueError, match=says):
        _scenario(**sections)
