"""The ensemble loop: N vessels through the same cores equal N single-vessel runs, member by
member; what cannot share a batch is refused by name. And the counter-based noise it relies on."""

import math
from typing import Any

import numpy as np
import pytest

from dp_common.noise import normals, uniforms
from dp_hil.scenario.scenario import merged, read_scenario_data, scenario_from_dict
from dp_hil.sim.closed_loop import simulate
from dp_hil.sim.ensemble import simulate_ensemble
from test.paths import SCENARIOS


def _members(name: str, changes: list[dict[str, Any]], duration_s: float) -> list[Any]:
    data = merged(read_scenario_data(SCENARIOS / f"{name}.yaml"), {"duration_s": duration_s})
    return [scenario_from_dict(merged(data, c)) for c in changes]


def _worst(members: list[Any]) -> float:
    """The largest difference between a member of the batch and its own single-vessel run,
    per signal relative to that signal's largest magnitude (absolute below 1): the two loops
    do the same arithmetic in another order (a matrix product per vessel or for the batch)."""
    batch = simulate_ensemble(members)
    assert len(batch) == len(members)
    worst = 0.0
    for member, run in zip(members, batch, strict=True):
        single = simulate(member)
        for name, deviation in single.max_deviation(run).items():
            scale = max(1.0, float(np.nanmax(np.abs(getattr(single, name)))))
            worst = max(worst, deviation / scale)
    return worst


SEEDS = [{"environment": {"seed": s}} for s in (1, 2, 3)]


@pytest.mark.parametrize(
    ("name", "changes", "duration_s"),
    [
        ("paper", [{}, {"setpoint": {"x": 1.0, "y": -2.0, "psi_deg": 170.0}}], 40.0),
        ("paper_saturated", [{}, {"initial": {"x": 0.5, "y": 0.2, "psi_deg": -20.0}}], 20.0),
        ("cs2_weather", SEEDS, 20.0),
        ("sea_moderate", SEEDS, 20.0),  # waves, noisy sensors, dropouts, passive observer
        ("sea_rough", [{**s, "control_law": "pid", "observer": "none"} for s in SEEDS], 20.0),
    ],
)
def test_every_member_equals_its_single_vessel_run(
    name: str, changes: list[dict[str, Any]], duration_s: float
) -> None:
    assert _worst(_members(name, changes, duration_s)) < 1e-12


def test_members_may_differ_in_their_environment_and_estimator() -> None:
    # what the capability plot batches: one direction and wind speed per member
    changes = [
        {
            "wind": {"speed_mps": speed, "direction_deg": towards},
            "waves": {"hs_m": speed / 4.0, "tp_s": 6.0 + speed / 3.0, "direction_deg": towards},
            "current": {"direction_deg": towards},
            "estimator": {"wave_period_s": (6.0 + speed / 3.0) / math.sqrt(70.0)},
        }
        for speed, towards in ((6.0, 0.0), (12.0, 95.0), (9.0, 250.0))
    ]
    assert _worst(_members("sea_moderate", changes, 10.0)) < 1e-12


def test_a_reference_model_and_qp_allocation_batch_too() -> None:
    over = {"reference_model": {"enabled": True}, "allocation": {"method": "qp"}}
    changes = [
        {**over, "setpoint": {"x": 0.6, "y": 0.3, "psi_deg": 20.0}},
        {**over, "setpoint": {"x": -0.4, "y": 0.5, "psi_deg": -45.0}},
    ]
    assert _worst(_members("paper_saturated", changes, 15.0)) < 1e-12


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ([{}, {"control_law": "pid"}], "controller.law: the members differ in kind"),
        ([{}, {"rate_hz": 50.0}], "differ in dt"),
        ([{}, {"wind": {"speed_mps": 0.0, "gust_sigma_mps": 0.0}}], "wind is on in some"),
        ([{}, {"gains": {"K0": [6.0, 6.0, 6.0]}}], "observer.K0: the members differ"),
    ],
)
def test_what_a_batch_cannot_share_is_named(changes: list[dict[str, Any]], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        simulate_ensemble(_members("sea_calm", changes, 1.0))


def test_an_empty_ensemble_is_refused() -> None:
    with pytest.raises(ValueError, match="no members"):
        simulate_ensemble([])


def test_noise_is_standard_normal_and_independent_across_samples_and_seeds() -> None:
    seeds = np.arange(200)
    z = np.stack([normals(seeds, k, 7, 6) for k in range(500)])  # (k, seed, draw)
    flat = z.reshape(-1)
    assert abs(flat.mean()) < 0.005 and abs(flat.std() - 1.0) < 0.005
    # 4th moment of N(0, 1) is 3; the tails are there
    assert abs(np.mean(flat**4) - 3.0) < 0.05
    assert np.mean(np.abs(flat) > 3.0) == pytest.approx(2.7e-3, rel=0.1)
    for a, b in ((z[1:], z[:-1]), (z[:, 1:], z[:, :-1]), (z[..., 1:], z[..., :-1])):
        assert abs(np.corrcoef(a.reshape(-1), b.reshape(-1))[0, 1]) < 0.01
    u = uniforms(seeds, 3, 7, 1000).reshape(-1)
    assert 0.0 < u.min() and u.max() < 1.0
    assert np.histogram(u, bins=10, range=(0, 1))[0] == pytest.approx(20000, rel=0.03)


def test_noise_is_a_pure_function_of_seed_sample_and_stream() -> None:
    batch = normals(np.array([5, 6]), 11, 3, 6)
    np.testing.assert_array_equal(batch[0], normals(5, 11, 3, 6))
    np.testing.assert_array_equal(batch[1], normals(6, 11, 3, 6))
    assert not np.allclose(normals(5, 11, 3, 6), normals(5, 11, 4, 6))  # another stream
    assert not np.allclose(normals(5, 11, 3, 6), normals(5, 12, 3, 6))  # another sample
    assert normals(2**70 + 5, 1, 0, 6) == pytest.approx(normals(5, 1, 0, 6))  # mod 2^64


def test_the_benchmark_refuses_bad_sizes_and_runs_a_small_one(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from dp_hil.cli import main

    paper = str(SCENARIOS / "paper.yaml")
    assert main(["bench-ensemble", paper, "--sizes", "0,4"]) == 2
    assert "--sizes: comma-separated batch sizes >= 1" in capsys.readouterr().err
    assert main(["bench-ensemble", paper, "--sizes", "1,3", "--duration", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "| paper | 50 |" in out and "N = 3 [vessel-steps/s]" in out
    assert "| plant (plant_step) |" in out
