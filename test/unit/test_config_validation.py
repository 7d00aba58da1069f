"""Every invalid configuration is a ValueError naming the parameter, the rule and the value."""

import math

import numpy as np
import pytest

from dp_allocation.allocation import AllocationConfig
from dp_common.thrusters import CS2_THRUSTERS, Thruster
from dp_common.vessel import VesselModel
from dp_control.backstepping import BacksteppingConfig
from dp_hil.scenario.scenario import scenario_from_dict
from dp_observer.observer import ObserverConfig
from dp_plant.environment import Weather
from dp_plant.plant import PlantConfig

INVALID = [
    (lambda: VesselModel(M=[25.8, -1.0, 2.76]), r"M must be positive definite: lambda_min = -1"),
    (lambda: VesselModel(M=[[1, 2, 0], [0, 1, 0], [0, 0, 1]]), "M must be symmetric"),
    (lambda: VesselModel(M=[1.0, 2.0]), "M: expected 3 diagonal entries, 9 row-major"),
    (lambda: VesselModel(D=[2.0, -7.0, 0.5]), "D must be positive semi-definite"),
    (lambda: VesselModel(M=[1.0, math.inf, 1.0]), "M: every entry must be finite"),
    (
        lambda: ObserverConfig(K0=np.diag([0.4, 5, 5])),
        r"K0 violates the observer condition of eq 11: "
        r"lambda_min\(K0\) = 0.4 must be > 0.5",
    ),
    (
        lambda: ObserverConfig(K0=np.diag([0.8, 5, 5])),
        r"K0 violates the closed-loop condition K0 > I",
    ),
    (lambda: ObserverConfig(K0=np.diag([-1.0, 5, 5])), "K0 must be positive definite"),
    (lambda: ObserverConfig(K0=[[5, 1, 0], [0, 5, 0], [0, 0, 5]]), "K0 must be symmetric"),
    (
        lambda: BacksteppingConfig(K1=np.diag([0.3, 2, 2])),
        r"K1 violates the closed-loop condition "
        r"K1 > I/2 of eq 18-19: lambda_min\(K1\) = 0.3",
    ),
    (
        lambda: BacksteppingConfig(K2=np.diag([7, 0.9, 7])),
        r"K2 violates the closed-loop condition "
        r"K2 > I of eq 18-19: lambda_min\(K2\) = 0.9",
    ),
    (lambda: BacksteppingConfig(K1=[[2, 0.1, 0], [0.1, 2, 0], [0, 0, 2]]), "K1 must be diagonal"),
    (lambda: BacksteppingConfig(K2=[7.0, 7.0]), "K2: expected 3 diagonal entries"),
    (
        lambda: Thruster("x", 0.0, 0.0, "heave"),
        r"thruster 'x' kind must be one of \['fixed', 'tunnel', 'azimuth', 'surge', 'sway'\]",
    ),
    (lambda: Thruster("x", 0.0, 0.0, "surge", 0.0), "thruster 'x' max_thrust_N must be > 0"),
    (lambda: Thruster("x", math.nan, 0.0, "surge"), "thruster 'x' x must be finite"),
    (lambda: PlantConfig(substeps=0), "substeps must be an integer >= 1, got 0"),
    (lambda: Weather(d=[1.0, 2.0]), "disturbance.d: expected 3 numbers"),
    (lambda: PlantConfig(thrusters=CS2_THRUSTERS[:1] * 3), "thrusters: names must be unique"),
    (
        lambda: AllocationConfig(method="pseudo"),
        r"allocation method must be one of \['clip', 'scale', 'qp'\]",
    ),
    (lambda: scenario_from_dict({"rate_hz": 0}), "rate_hz must be a finite number > 0, got 0"),
    (lambda: scenario_from_dict({"gains": {"K9": [1, 1, 1]}}), r"gains.K9: unknown key"),
    (lambda: scenario_from_dict({"obsever": "none"}), "obsever: unknown key"),
    (lambda: scenario_from_dict({"observer": "kalman"}), r"observer must be one of \['nonlinear'"),
    (
        lambda: scenario_from_dict({"vessel": {"thrusters": [{"name": "a", "x": 0}]}}),
        r"thrusters\[0\]: missing keys",
    ),
    (
        lambda: scenario_from_dict({"allocation": {"thrust_limits_N": [1, 2]}}),
        r"allocator: parameter thrusters.max_thrust_N: thrusters.max_thrust_N: expected 3",
    ),
]


@pytest.mark.parametrize(("build", "match"), INVALID)
def test_invalid_config_is_rejected_with_its_reason(build, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        build()


def test_paper_configuration_is_valid() -> None:
    scn = scenario_from_dict({"duration_s": 40.0})
    assert scn.observer.config is not None
    np.testing.assert_array_equal(np.diag(scn.observer.config.K0), [5.0, 5.0, 5.0])
    np.testing.assert_array_equal(np.diag(scn.controller.config.law.K2), [7.0, 7.0, 7.0])


def test_observer_alone_may_use_a_gain_below_the_closed_loop_bound() -> None:
    cfg = ObserverConfig(K0=np.diag([0.8, 0.8, 0.8]), closed_loop_bound=False)
    assert cfg.K0[0, 0] == 0.8


def test_the_cli_names_a_bad_domain_id_and_has_a_version(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from dp_hil.cli import main

    assert main(["run", "config/scenarios/paper.yaml", "--domain-id", "300"]) == 2
    assert "ROS domain ids are 0-232 (Fast DDS's ports), got 300" in capsys.readouterr().err
    assert main(["bench", "--domain-id", "x"]) == 2
    assert "'x' is not an integer" in capsys.readouterr().err
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("dp-hil ")
