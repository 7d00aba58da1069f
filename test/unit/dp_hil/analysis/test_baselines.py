"""`dp-hil baselines`: the laws side by side on one scenario, in process."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dp_hil.analysis.baselines import LAWS
from dp_hil.cli import main
from test.paths import SCENARIOS

SEA = SCENARIOS / "sea_moderate.yaml"


def test_baselines_table_has_every_law_and_the_station_keeping_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["baselines", str(SEA), "--duration", "2", "--out", str(tmp_path)]) == 0
    table = capsys.readouterr().out
    for law in LAWS:
        assert f"| {law} | simulate |" in table
    rows = json.loads((tmp_path / "baselines.json").read_text())
    assert [r["law"] for r in rows] == list(LAWS)
    by_law = {r["law"]: r for r in rows}
    for row in rows:
        assert row["position_rms_m"] > 0.0 and row["thrust_energy"] > 0.0
    # the laws really differ: PID ignores d_hat, the unfiltered estimate follows the waves
    assert by_law["pid"]["thrust_rms_N"] != by_law["backstepping+observer"]["thrust_rms_N"]
    assert (
        by_law["backstepping+observer, no wave filter"]["estimate_position_rms_m"]
        > by_law["backstepping+observer"]["estimate_position_rms_m"]
    )


def test_an_unknown_law_or_run_kind_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["baselines", str(SEA), "--law", "lqr", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "argument --law: unknown law 'lqr'" in err and len(err.splitlines()) == 1
    assert main(["baselines", str(SEA), "--run", "hil", "--out", str(tmp_path)]) == 2
    assert "argument --run: invalid choice: 'hil'" in capsys.readouterr().err
