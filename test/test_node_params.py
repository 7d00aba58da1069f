"""The nodes' parameter contract (ROS-free): the graph gets exactly the scenario's configs."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from dp_hil.node_params import (
    ALLOCATOR,
    CONTRACTS,
    CONTROLLER,
    OBSERVER,
    PLANT,
    params_file_data,
    scenario_parameters,
)
from dp_hil.scenario.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "scenarios" / "paper.yaml"


def test_scenario_parameters_rebuild_the_scenario_configs() -> None:
    scn = load_scenario(PAPER)
    params = scenario_parameters(scn, "lockstep")
    plant = PLANT.settings(params["plant"])
    np.testing.assert_array_equal(plant.config.model.M, scn.plant.model.M)
    np.testing.assert_array_equal(plant.config.B, scn.plant.B)
    np.testing.assert_array_equal(plant.config.d, scn.plant.d)
    np.testing.assert_array_equal(plant.eta0, scn.eta0)
    assert (plant.mode, plant.rate_hz, plant.duration_s) == ("lockstep", 100.0, 40.0)
    observer = OBSERVER.settings(params["observer"])
    assert observer.config is not None and scn.observer is not None
    np.testing.assert_array_equal(observer.config.K0, scn.observer.K0)
    controller = CONTROLLER.settings(params["controller"])
    np.testing.assert_array_equal(controller.config.law.K2, scn.controller.K2)
    np.testing.assert_array_equal(controller.initial_setpoint, scn.eta_d)
    allocator = ALLOCATOR.settings(params["allocator"])
    np.testing.assert_array_equal(allocator.config.limits, [math.inf] * 3)
    assert allocator.publish_allocated is False  # only an observer fed what was sent needs it


def test_defaults_are_the_paper_vessel_and_gains() -> None:
    for name, contract in CONTRACTS.items():
        assert contract.settings() is not None, name
    assert CONTROLLER.settings().initial_setpoint is None  # NaN: hold the first pose


def test_observer_none_disables_the_observer_node() -> None:
    scn = load_scenario(ROOT / "config" / "scenarios" / "paper_no_observer.yaml")
    assert OBSERVER.settings(scenario_parameters(scn, "realtime")["observer"]).config is None


@pytest.mark.parametrize(
    ("contract", "overrides", "match"),
    [
        (OBSERVER, {"gains.K0": [0.3, 5.0, 5.0]}, "K0 violates the observer condition of eq 11"),
        (CONTROLLER, {"gains.K2": [7.0, 0.5, 7.0]}, "K2 violates the closed-loop condition"),
        (PLANT, {"mode": "turbo"}, r"mode must be one of \['lockstep', 'realtime'\]"),
        (PLANT, {"thrusters.x": [0.0, 0.0]}, "thrusters.x: expected 3 entries"),
        (PLANT, {"duration_s": -1.0}, "duration_s must be >= 0"),
        (
            ALLOCATOR,
            {"allocation.method": "pseudo"},
            r"allocation.method must be one of \[.clip., .scale., .qp.\]",
        ),
        (CONTROLLER, {"gains.K3": [1.0]}, "controller: unknown parameter 'gains.K3'"),
    ],
)
def test_invalid_parameters_are_rejected_with_their_reason(contract, overrides, match) -> None:
    with pytest.raises(ValueError, match=match):
        contract.settings(overrides)


def test_every_spec_has_a_description_and_a_default_of_its_type() -> None:
    for contract in CONTRACTS.values():
        for spec in contract.specs:
            assert spec.description, spec.name
            assert spec.default is not None, spec.name


def test_shipped_params_file_is_the_paper_scenario(tmp_path: Path) -> None:
    # config/dp_hil.params.yaml is generated; it must not drift from paper.yaml.
    out = tmp_path / "p.yaml"
    subprocess.run(
        [sys.executable, "-m", "dp_hil", "params", str(PAPER), "--out", str(out)], check=True
    )
    shipped = yaml.safe_load((ROOT / "config" / "dp_hil.params.yaml").read_text())
    assert shipped == yaml.safe_load(out.read_text())
    expected = params_file_data(
        scenario_parameters(load_scenario(PAPER), "realtime", autostart=True), "/**"
    )
    assert shipped == expected
