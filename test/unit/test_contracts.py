"""The nodes' parameter contracts (ROS-free): one schema from the scenario file to every core.

The round trip is generated from the contracts: for every parameter of every node, a scenario
that changes it gives the same settings in process as through a ROS params file, and the change
reaches the settings (no parameter is silently ignored).
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from dp_allocation.params import ALLOCATOR
from dp_common.params import ParamSpec
from dp_control.params import CONTROLLER, LAWS
from dp_hil.scenario.params_file import params_file_data, params_yaml
from dp_hil.scenario.scenario import CONTRACTS, RATE_FOLLOWERS, load_scenario, scenario_from_dict
from dp_observer.params import OBSERVER, THRUST_SOURCES
from dp_plant.params import PLANT
from test.paths import ROOT

PAPER = ROOT / "config" / "scenarios" / "paper.yaml"
BASE: dict[str, Any] = {"plant": {"duration_s": 1.0}}


# CyberShip II's bow thruster as an azimuth (with limits: the constrained allocation needs them)
AZIMUTH = {
    "thrusters.axis": ["fixed", "fixed", "azimuth"],
    "thrusters.max_thrust_N": [4.0, 4.0, 2.0],
}
RANGED = {  # the bow azimuth within +/- 120 deg (a range is both ends or none)
    **AZIMUTH,
    "thrusters.angle_min_deg": [-math.inf, -math.inf, -120.0],
    "thrusters.angle_max_deg": [math.inf, math.inf, 120.0],
}
# thruster parameters whose alternative the generic rule cannot make up: (value, context)
THRUSTER_CASES: dict[str, tuple[Any, dict[str, Any]]] = {
    "thrusters.max_astern_N": ([1.0, 1.0, 0.5], {"thrusters.max_thrust_N": [4.0, 4.0, 2.0]}),
    "thrusters.slew_deg_s": ([math.inf, math.inf, 90.0], AZIMUTH),
    "thrusters.angle_min_deg": ([-math.inf, -math.inf, -100.0], RANGED),
    "thrusters.angle_max_deg": ([math.inf, math.inf, 100.0], RANGED),
    "thrusters.forbidden_deg": (["none", "none", "150..210"], AZIMUTH),
    "failures": (["1.0:bow"], {}),
    "failed_thrusters": (["bow"], {}),
    "command_udp": ("127.0.0.1:10111", {}),  # a string whose alternative is no suffix
}


def _alternative(spec: ParamSpec) -> Any:
    """A valid value other than the default, derived from the default's type."""
    d = spec.default
    if isinstance(d, bool):
        return not d
    if isinstance(d, int):
        return d + 1
    if isinstance(d, float):
        return 4.0 if math.isinf(d) else d * 1.5 if d else 0.5
    if isinstance(d, str):
        others = [c for c in spec.choices or (d + "_x",) if c != d]
        return others[0] if others else d
    if d and isinstance(d[0], str):
        return list(reversed(d)) if spec.choices is None and len(set(d)) > 1 else list(d)
    out = []
    for i, x in enumerate(d):
        if math.isnan(x):
            out.append([1.0, 2.0, 0.1][i % 3])
        elif math.isinf(x):
            out.append([4.0, 4.0, 2.0][i % 3])
        elif x == 0.0:
            out.append([0.1, 0.2, 0.01][i % 3])
        else:
            out.append(x * 1.25)
    return out


def _case(node: str, spec: ParamSpec) -> tuple[dict[str, Any], dict[str, Any]]:
    """(scenario data with the parameter at its default, the same with the alternative)."""
    section = spec.name.rsplit(".", 1)[0] if "." in spec.name else None
    switch = f"{section}.enabled" if section else None
    extra = {}
    if switch and switch != spec.name and any(s.name == switch for s in CONTRACTS[node].specs):
        extra[switch] = True  # a part's parameters only count when the part is on
    if node == "controller" and section in LAWS:
        extra["law"] = section  # a law's parameters only count when it is the law
    if spec.name == "sensors.velocity":
        extra["sensors.ideal"] = False  # ideal sensors always measure the velocity
    value = 2.0 if spec.name == "duration_s" else _alternative(spec)
    if spec.name in THRUSTER_CASES:  # a value only an azimuth (or a real propeller) takes
        value, context = THRUSTER_CASES[spec.name]
        extra.update(context)
        if context and node == "allocator":
            extra["allocation.method"] = "constrained"
    base = {**BASE, node: {**BASE.get(node, {}), **extra}}
    changed = {**base, node: {**base[node], spec.name: value}}
    if spec.name == "rate_hz":  # one rate: the plant's, the estimator's, the gains' check
        changed = {
            **changed,
            **{n: {**changed.get(n, {}), "rate_hz": value} for n in ("plant", *RATE_FOLLOWERS)},
        }
    return base, changed


def _same(a: Any, b: Any) -> bool:
    try:
        np.testing.assert_equal(_plain(a), _plain(b))
    except AssertionError:
        return False
    return True


def _plain(obj: Any) -> Any:
    if hasattr(obj, "__dataclass_fields__"):
        return {k: _plain(getattr(obj, k)) for k in obj.__dataclass_fields__}
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, tuple | list):
        return [_plain(x) for x in obj]
    return obj


def _through_params_file(scn: Any, node: str) -> Any:
    text = params_yaml(params_file_data(scn.graph_parameters(scn.plant.mode), "/cs2"))
    values = dict(yaml.safe_load(text)[f"/cs2/{node}"]["ros__parameters"])
    values.pop("use_sim_time")
    return CONTRACTS[node].settings(values)


CASES = [(node, spec) for node, c in CONTRACTS.items() for spec in c.specs if not spec.runtime_only]
RUNTIME_ONLY = [
    (node, spec) for node, c in CONTRACTS.items() for spec in c.specs if spec.runtime_only
]


@pytest.mark.parametrize(("node", "spec"), RUNTIME_ONLY, ids=[s.name for _, s in RUNTIME_ONLY])
def test_a_runtime_only_parameter_is_refused_in_a_scenario(node: str, spec: ParamSpec) -> None:
    _, changed_data = _case(node, spec)
    with pytest.raises(ValueError, match=rf"{spec.name}: set on a running graph only"):
        scenario_from_dict(changed_data)


@pytest.mark.parametrize(("node", "spec"), CASES, ids=[f"{n}:{s.name}" for n, s in CASES])
def test_every_parameter_goes_from_the_scenario_to_the_core_alike_in_process_and_in_ros(
    node: str, spec: ParamSpec
) -> None:
    base_data, changed_data = _case(node, spec)
    base, changed = scenario_from_dict(base_data), scenario_from_dict(changed_data)
    in_process = getattr(changed, node)
    assert _same(_through_params_file(changed, node), in_process)
    if spec.choices is None or len(spec.choices) > 1:
        assert not _same(getattr(base, node), in_process), f"{spec.name} is ignored"


def test_every_spec_has_a_description_a_typed_default_and_a_valid_default() -> None:
    for contract in CONTRACTS.values():
        assert contract.settings() is not None, contract.node_name
        for spec in contract.specs:
            assert spec.description, spec.name
            assert spec.coerce(spec.default) == spec.default or spec.name == "initial_setpoint"
    assert CONTROLLER.settings().initial_setpoint is None  # NaN: hold the first pose


def test_defaults_are_the_paper_vessel_and_gains() -> None:
    np.testing.assert_array_equal(np.diag(PLANT.settings().config.model.M), [25.8, 33.8, 2.76])
    np.testing.assert_array_equal(np.diag(CONTROLLER.settings().config.law.K1), [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(np.diag(CONTROLLER.settings().config.law.K2), [7.0, 7.0, 7.0])
    cfg = OBSERVER.settings().config
    assert cfg is not None
    np.testing.assert_array_equal(np.diag(cfg.K0), [5.0, 5.0, 5.0])
    assert OBSERVER.spec("thrust_source").choices == THRUST_SOURCES


def test_the_model_defaults_to_the_true_vessel_and_may_differ_from_it() -> None:
    paper = load_scenario(PAPER)
    np.testing.assert_array_equal(paper.controller.config.law.model.M, paper.plant.config.model.M)
    full = load_scenario(ROOT / "config" / "scenarios" / "cs2_full_model.yaml")
    assert full.plant.config.model.M[1, 2] == 1.0115 and full.plant.config.model.D[2, 1] == 0.1
    for model in (full.controller.config.law.model, full.observer.config.model):  # type: ignore[union-attr]
        np.testing.assert_array_equal(model.M, np.diag([25.8, 33.8, 2.76]))
        np.testing.assert_array_equal(model.D, np.diag([2.0, 7.0, 0.5]))


def test_observer_none_disables_the_observer_node() -> None:
    scn = load_scenario(ROOT / "config" / "scenarios" / "paper_no_observer.yaml")
    assert scn.observer.config is None


@pytest.mark.parametrize(
    ("contract", "overrides", "match"),
    [
        (OBSERVER, {"gains.K0": [0.3, 5.0, 5.0]}, "K0 violates the observer condition of eq 11"),
        (CONTROLLER, {"gains.K2": [7.0, 0.5, 7.0]}, "K2 violates the closed-loop condition"),
        (PLANT, {"mode": "turbo"}, r"mode must be one of \['lockstep', 'realtime'\]"),
        (PLANT, {"thrusters.x": [0.0, 0.0]}, "thrusters.x: expected 3 entries"),
        (PLANT, {"duration_s": -1.0}, r"duration_s \(0 = until stopped\) must be >= 0"),
        (PLANT, {"substeps": 2.5}, "substeps: expected an integer"),
        (
            ALLOCATOR,
            {"allocation.method": "pseudo"},
            r"allocation.method must be one of \[.clip., .scale., .qp., .pinv., .constrained.\]",
        ),
        (CONTROLLER, {"gains.K3": [1.0]}, "controller: unknown parameter 'gains.K3'"),
        (CONTROLLER, {"fuzzy.enabled": "false"}, "fuzzy.enabled: expected true or false"),
    ],
)
def test_invalid_parameters_are_rejected_with_their_reason(contract, overrides, match) -> None:
    with pytest.raises(ValueError, match=match):
        contract.settings(overrides)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"plant": {"substep": 4}}, r"plant.substep: unknown plant parameter"),
        ({"rate_hz": 50, "plant": {"rate_hz": 20}}, r"sets plant parameter rate_hz again"),
        ({"setpoint": {"x": 1.0}}, r"setpoint: missing keys \['y', 'psi_deg'\]"),
        ({"model": {"K": 1}}, r"model.K: unknown key"),
        ({}, r"duration_s: a scenario needs a run length > 0"),
    ],
)
def test_scenario_keys_are_checked(data: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        scenario_from_dict(data)


def test_shipped_params_file_is_the_paper_scenario(tmp_path: Path) -> None:
    # config/dp_hil.params.yaml is generated; it must not drift from paper.yaml. It holds the
    # setpoint until stopped (--duration 0: no duration_s, the plant's default 0 = never stop).
    out = tmp_path / "p.yaml"
    command = ["params", str(PAPER), "--duration", "0", "--out", str(out)]
    subprocess.run([sys.executable, "-m", "dp_hil", *command], check=True)
    shipped = yaml.safe_load((ROOT / "config" / "dp_hil.params.yaml").read_text())
    assert shipped == yaml.safe_load(out.read_text())
    paper = load_scenario(PAPER)
    changed = paper.changed_parameters("realtime")
    assert changed["plant"].pop("duration_s") == 40.0
    expected = params_file_data(changed, "/**")
    assert shipped == expected
    assert "duration_s" not in shipped["/**/plant"]["ros__parameters"]
    # only what differs from the nodes' own defaults; with them, every value of the scenario
    for node, values in paper.graph_parameters("realtime").items():
        written = shipped[f"/**/{node}"]["ros__parameters"]
        rebuilt = CONTRACTS[node].values({k: v for k, v in written.items() if k != "use_sim_time"})
        if node == "plant":
            assert rebuilt.pop("duration_s") == 0.0
            assert values.pop("duration_s") == 40.0
        assert _same(rebuilt, values), node


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("control_law: foo", r"control_law must be one of \['backstepping', 'pid'\], got 'foo'"),
        (
            "current: {speed_mps: -1}",
            r"parameter current.speed_mps: current.speed_mps must be >= 0",
        ),
        ("wind: {gust: 3}", r"wind.gust: unknown key; allowed: \['air_density'"),
        ("bias: {time_constant_s: 0}", r"bias.time_constant_s must be > 0"),
        ("waves: {hs_m: 20}", r"parameter waves.hs_m: waves.hs_m must be in \[0, 14"),
        ("waves: {hs_m: 2, tp_s: 1}", r"parameter waves.tp_s: waves.tp_s must be in \[3"),
        ("waves: {hs_m: 2, gamma: -3.3}", r"parameter waves.gamma: waves.gamma must be in"),
        ("waves: {hs_m: 2, drift_c_y: -0.3}", r"waves.drift_c_y must be >= 0"),
        ("sensors: {position_noise_m: -0.1}", r"sensors.position_noise_m"),
        ("sensors: {rate_hz: 30}", r"sensors.rate_hz 30 must divide rate_hz 100"),
        ("sensors: perfect", r"sensors must be 'ideal' or a mapping"),
        ("sensors: {noise: 1}", r"sensors.noise: unknown key"),
        ("estimator: {wave_period_s: -1}", r"estimator.wave_period_s"),
        # the ranges the nodes' parameter descriptors hold apply to simulate and run alike
        ("rate_hz: 3000", r"plant: parameter rate_hz must be in \[1, 1000\], got 3000.0"),
        ("rate_hz: true", r"rate_hz: expected a number, got True"),
        ("reference_model: {enabled: 'false'}", r"enabled: expected true or false, got 'false'"),
        ("rate_hz: fast", r"rate_hz: expected a number, got 'fast'"),
    ],
)
def test_a_bad_scenario_is_one_line_naming_the_key_and_exit_2_before_any_process(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    text: str,
    match: str,
) -> None:
    from dp_hil.cli import main

    monkeypatch.chdir(tmp_path)  # a run would create runs/<name>/ here
    path = tmp_path / "bad.yaml"
    path.write_text(f"duration_s: 10\n{text}\n")
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("dp-hil run: error: ")
    assert re.search(match, err), err
    assert not (tmp_path / "runs").exists()  # refused before any directory or process


@pytest.mark.parametrize("command", ["run", "simulate"])
def test_an_empty_scenario_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    from dp_hil.cli import main

    path = tmp_path / "empty.yaml"
    path.write_text("")
    assert main([command, str(path), "--duration", "5", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [
        f"dp-hil {command}: error: {path}: the scenario file is empty; a scenario names at least "
        "its run (e.g. copy config/scenarios/paper.yaml)"
    ]
    assert not (tmp_path / "o").exists()
