"""Gains fit for the sample rate: the zero-order-hold vessel against its closed form, the two
rules of dp_common.sampled on the laws' linearised loops (dp_control.sampling), and the rules
against the in-process loop, which runs the refused gains anyway."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dp_common.sampled import expm, loop_problem, zoh
from dp_common.vessel import VesselModel
from dp_control.backstepping import BacksteppingConfig
from dp_control.controller import ControllerConfig
from dp_control.fuzzy import FuzzyConfig
from dp_control.params import CONTROLLER
from dp_control.pid import PidConfig
from dp_control.sampling import loop_matrix, sampled_loop_problem
from dp_hil.scenario.scenario import Scenario, load_scenario
from dp_hil.sim.closed_loop import simulate
from dp_observer.params import OBSERVER
from dp_plant.plausibility import ImplausibleRun
from test.paths import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"
I3 = np.eye(3)
RATES = (20.0, 100.0, 200.0)


def test_expm_is_the_exponential_of_a_jordan_block_and_of_a_diagonal() -> None:
    np.testing.assert_allclose(expm(np.array([[0.0, 3.0], [0.0, 0.0]])), [[1.0, 3.0], [0.0, 1.0]])
    np.testing.assert_allclose(expm(np.diag([-40.0, 2.0])), np.diag(np.exp([-40.0, 2.0])))


def test_the_held_vessel_is_the_closed_form_of_one_degree_of_freedom() -> None:
    """m nu' = tau - d nu, w' = nu, tau held over T: a = exp(-d T / m)."""
    m, d, t = 25.8, 2.0, 0.05
    ad, bd = zoh(VesselModel(np.diag([m, 33.8, 2.76]), np.diag([d, 7.0, 0.5])), t)
    a = math.exp(-d * t / m)
    np.testing.assert_allclose(ad[3, 3], a)
    np.testing.assert_allclose(ad[0, 3], m / d * (1 - a))
    np.testing.assert_allclose(bd[3, 0], (1 - a) / d)
    np.testing.assert_allclose(bd[0, 0], t / d - m / d**2 * (1 - a))


def _backstepping(k1: float, k2: float = 7.0, fuzzy: bool = False) -> ControllerConfig:
    law = BacksteppingConfig(K1=k1 * I3, K2=k2 * I3)
    return ControllerConfig(law, FuzzyConfig() if fuzzy else None)


def _boundary(rate: float, unstable: bool) -> float:
    """The K1 (scalar) where the check starts to refuse: by rule 2, or by rule 1 only."""
    lo, hi = 2.0, 1e5
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        problem = sampled_loop_problem(_backstepping(mid), rate)
        refused = problem is not None and ("unstable" in problem or not unstable)
        lo, hi = (lo, mid) if refused else (mid, hi)
    return hi


@pytest.mark.parametrize("rate", RATES)
def test_the_papers_gains_pass_at_every_rate_with_and_without_fuzzy_and_pid_too(
    rate: float,
) -> None:
    assert sampled_loop_problem(_backstepping(2.0), rate) is None
    assert sampled_loop_problem(_backstepping(2.0, fuzzy=True), rate) is None
    pid = ControllerConfig(PidConfig(np.array([0.5, 0.5, 0.6])))
    assert sampled_loop_problem(pid, rate) is None


@pytest.mark.parametrize("rate", RATES)
def test_the_bounds_are_one_and_two_radians_per_sample_as_the_closed_form_says(
    rate: float,
) -> None:
    """For K1 well above M^-1 K2 the position mode is z = 1 - K1 T: it crosses 0 (rule 2) near
    K1 T = 1 and -1 (unstable) near K1 T = 2."""
    t = 1.0 / rate
    assert 0.9 < _boundary(rate, unstable=False) * t < 1.0
    assert 1.8 < _boundary(rate, unstable=True) * t < 2.0


def test_the_check_names_the_rule_and_the_pole() -> None:
    problem = sampled_loop_problem(_backstepping(1e4), 20.0)
    assert problem is not None and "unstable" in problem and "|z| = 528.4" in problem
    problem = sampled_loop_problem(_backstepping(25.0), 20.0)
    assert problem is not None and "faster than 20 Hz can carry" in problem
    assert loop_problem(np.diag([0.5, 0.9]), 20.0, "x") is None


def test_fuzzy_weights_add_their_own_modes_to_the_loop() -> None:
    dt = 0.05
    assert loop_matrix(_backstepping(2.0), dt).shape == (6, 6)
    assert loop_matrix(_backstepping(2.0, fuzzy=True), dt).shape == (12, 12)
    pid = ControllerConfig(PidConfig(np.array([0.5, 0.5, 0.6])), FuzzyConfig())
    assert loop_matrix(pid, dt).shape == (15, 15)


def test_a_run_time_gain_beyond_the_rate_is_refused_by_the_contract_naming_it() -> None:
    values = {**CONTROLLER.values(), "rate_hz": 20.0, "gains.K1": [1e4, 1e4, 1e4]}
    with pytest.raises(ValueError, match=r"parameter gains.K1: the sampled closed loop at 20 Hz"):
        CONTROLLER.validated(values)
    values = {**OBSERVER.values(), "rate_hz": 20.0, "gains.K0": [1e4, 1e4, 1e4]}
    with pytest.raises(ValueError, match=r"gains.K0: lambda_max\(K0\) = 1e\+04 1/s is beyond"):
        OBSERVER.validated(values)


def _run_anyway(scn: Scenario, k1: float) -> None:
    """The in-process loop with K1 set on its core config, past the contract's check."""
    law = dataclasses.replace(scn.controller.config.law, K1=k1 * I3)  # type: ignore[type-var]
    controller = dataclasses.replace(scn.controller, config=ControllerConfig(law))
    simulate(dataclasses.replace(scn, controller=controller))


@pytest.mark.parametrize("rate", RATES)
def test_in_process_an_accepted_gain_stays_stable_a_refused_unstable_one_fails(
    rate: float,
) -> None:
    """The largest K1 the check accepts keeps the in-process loop (RK4, the nonlinear cores)
    within the plausible state for 5 s; 3 % beyond the instability bound the run fails as
    implausible (docs/sampling.md has the band in between)."""
    scn = load_scenario(PAPER).with_timing(duration_s=5.0, rate_hz=rate)
    _run_anyway(scn, 0.99 * _boundary(rate, unstable=False))
    with pytest.raises(ImplausibleRun, match="left any plausible state"):
        _run_anyway(scn, 1.03 * _boundary(rate, unstable=True))
