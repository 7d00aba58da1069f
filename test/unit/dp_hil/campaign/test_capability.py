"""The DP capability plot's parts: the wind-sea relation, the co-linear environment, the
bisection on a real Dask cluster, bad input."""

from __future__ import annotations

import math
from typing import Any

import pytest

from dp_hil.campaign.capability import (
    Tolerance,
    capability,
    direction_limits,
    environment,
    held,
    sea_of_wind,
)
from dp_hil.cli import main
from dp_hil.scenario.scenario import read_scenario_data, scenario_from_dict
from dp_hil.sim.closed_loop import simulate
from test.paths import SCENARIOS

SEA = SCENARIOS / "sea_moderate.yaml"


def test_fully_developed_sea_of_a_wind_is_pierson_moskowitz() -> None:
    hs, tp = sea_of_wind(10.0)
    assert hs == pytest.approx(0.21 * 100.0 / 9.81)
    assert tp == pytest.approx(2.0 * math.pi * 10.0 / (0.877 * 9.81))
    assert sea_of_wind(0.0) == (0.0, 3.0) and sea_of_wind(60.0) == (14.0, 25.0)  # clamped


def test_wind_waves_and_current_come_from_one_direction_relative_to_the_heading() -> None:
    data = read_scenario_data(SEA)  # setpoint heading 30 deg
    env = environment(data, 12.0, 90.0)  # from starboard
    towards = (30.0 + 90.0 + 180.0) % 360.0
    assert env["wind"]["direction_deg"] == env["waves"]["direction_deg"] == towards
    assert env["current"]["direction_deg"] == towards and env["wind"]["speed_mps"] == 12.0
    scn = scenario_from_dict({**env, "duration_s": 1.0})
    assert scn.plant.config.environment.waves.hs == pytest.approx(sea_of_wind(12.0)[0])


def test_bisection_brackets_the_limit_on_a_dask_cluster() -> None:
    from distributed import Client, LocalCluster

    data = {**read_scenario_data(SEA), "duration_s": 12.0, "rate_hz": 20.0}
    tol = Tolerance(0.05, 3.0, 5.0)
    batched = direction_limits(data, [60.0, 90.0], tol, 30.0, 3)
    for row in batched:  # the ensemble bisection = a bisection of single-vessel runs
        lo, hi = 0.0, 30.0
        for _ in range(3):
            mid = 0.5 * (lo + hi)
            scn = scenario_from_dict(environment(data, mid, row["from_deg"]))
            lo, hi = (mid, hi) if held(simulate(scn), scn, tol) else (lo, mid)
        assert row["speed_mps"] == lo and row["runs"] == 4 and not row["capped"]
    assert 0.0 < batched[0]["speed_mps"] < 30.0
    with (
        LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        laws: dict[str, dict[str, Any]] = {"pid": {"control_law": "pid", "observer": "none"}}
        results = capability(SEA, laws, client, 180.0, tol, 30.0, 3, 12.0, 20.0)
    assert [r["from_deg"] for r in results["pid"]] == [0.0, 180.0]


def test_bad_capability_input_is_one_line_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["capability", str(SEA), "--law", "lqr"]) == 2
    assert "argument --law: unknown law 'lqr'" in capsys.readouterr().err
    assert main(["capability", str(SEA), "--step-deg", "0"]) == 2
    assert "argument --step-deg: must be >= 1 and <= 90, got 0" in capsys.readouterr().err
