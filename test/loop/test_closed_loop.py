"""The four cores in one process: the paper scenario converges, and the observer matters."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dp_hil.scenario.scenario import load_scenario
from dp_hil.sim.closed_loop import simulate
from dp_hil.sim.metrics import compute_metrics
from test.paths import SCENARIOS


def test_paper_scenario_meets_the_accuracy_bounds() -> None:
    scn = load_scenario(SCENARIOS / "paper.yaml")
    m = compute_metrics(simulate(scn), scn.eta_d)
    assert m["duration_s"] == pytest.approx(40.0)
    assert m["final_position_error_m"] < 0.02
    assert m["final_heading_error_deg"] < 0.1
    np.testing.assert_allclose(m["dhat_final"], [1.0, 1.0, 0.1], atol=1e-3)
    assert m["settling_time_s"] is not None


def test_without_observer_the_offset_is_the_closed_form_one() -> None:
    # At rest with d_hat = 0, eq (15) gives tau = -K2 R^T K1 z1, so z1 = R K1^-1 K2^-1 d:
    # |offset| = |d_xy| / (2 * 7) and heading offset d3 / 14.
    scn = load_scenario(SCENARIOS / "paper_no_observer.yaml").with_timing(duration_s=90.0)
    m = compute_metrics(simulate(scn), scn.eta_d)
    assert m["final_position_error_m"] > 0.03
    assert m["final_position_error_m"] == pytest.approx(math.sqrt(2) / 14, rel=1e-3)
    assert m["final_heading_error_deg"] == pytest.approx(math.degrees(0.1 / 14), rel=1e-3)


def test_lyapunov_function_decays_on_the_paper_run() -> None:
    scn = load_scenario(SCENARIOS / "paper.yaml")
    traj = simulate(scn)
    z1 = traj.eta - scn.eta_d
    v1 = 0.5 * np.sum(z1 * z1, axis=1)
    assert v1[-1] < 1e-5 * v1[0]
    # after the transient V1 is monotone (the closed loop is exponentially stable)
    late = v1[int(5 * scn.rate_hz) :]
    assert np.all(np.diff(late) <= 1e-15)


def test_cli_simulate_prints_metrics_json(tmp_path: Path) -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "dp_hil",
            "simulate",
            str(SCENARIOS / "paper.yaml"),
            "--json",
            "--duration",
            "5",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    m = json.loads(out.stdout)
    for key in (
        "final_position_error_m",
        "final_heading_error_deg",
        "settling_time_s",
        "iae_position",
        "max_abs_thrust_N",
        "thrust_energy",
        "dhat_final",
        "d_true_final",
    ):
        assert key in m
    assert set(m["max_abs_thrust_N"]) == {"stern_port", "stern_starboard", "bow"}
    assert "scenario paper" in out.stderr
    assert json.loads((tmp_path / "metrics.json").read_text()) == m
    assert (tmp_path / "trajectory.npz").exists()


def test_cli_rejects_a_bad_scenario_naming_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("gains: {K1: [0.2, 2, 2]}\n")
    out = subprocess.run(
        [sys.executable, "-m", "dp_hil", "simulate", str(bad)], capture_output=True, text=True
    )
    assert out.returncode == 2
    assert "bad.yaml" in out.stderr and "K1 violates the closed-loop condition" in out.stderr


def test_trajectory_file_round_trip(tmp_path: Path) -> None:
    traj = simulate(load_scenario(SCENARIOS / "paper.yaml").with_timing(duration_s=1.0))
    traj.save_npz(str(tmp_path / "t.npz"))
    back = type(traj).load_npz(str(tmp_path / "t.npz"))
    assert back.thruster_names == traj.thruster_names
    assert back.max_deviation(traj) == dict.fromkeys(back.max_deviation(traj), 0.0)
