"""Metrics of a run whose records end unevenly (a native `ros2 launch` bag stopped by Ctrl-C:
the nodes stop one after the other, so the last samples lack the estimate or the command)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from dp_hil.scenario.scenario import load_scenario
from dp_hil.sim.closed_loop import simulate
from dp_hil.sim.metrics import compute_metrics, last_finite, summary_lines
from test.paths import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"


def test_the_last_whole_row_is_the_final_value() -> None:
    rows = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [np.nan, 0.0, 0.0]])
    assert last_finite(rows) == [4.0, 5.0, 6.0]
    assert last_finite(np.full((2, 3), np.nan)) is None
    assert last_finite(np.zeros((0, 3))) is None


def test_a_run_cut_short_gives_finite_metrics_where_it_has_the_data() -> None:
    scn = load_scenario(PAPER).with_timing(duration_s=2.0, rate_hz=20.0)
    whole = simulate(scn)
    d_hat, u = whole.d_hat.copy(), whole.u_applied.copy()
    d_hat[-3:] = np.nan  # the observer stopped first
    u[-2:] = np.nan  # the plant's last periods unrecorded
    cut = dataclasses.replace(whole, d_hat=d_hat, u_applied=u)
    metrics = compute_metrics(cut, scn.eta_d)
    reference = compute_metrics(whole, scn.eta_d)
    assert metrics["dhat_final"] == [float(v) for v in whole.d_hat[-4]]
    assert all(math.isfinite(v) for v in metrics["max_abs_thrust_N"].values())
    assert math.isfinite(metrics["thrust_energy"])
    assert metrics["thrust_energy"] < reference["thrust_energy"]
    assert "nan" not in "\n".join(summary_lines("cut", metrics))
