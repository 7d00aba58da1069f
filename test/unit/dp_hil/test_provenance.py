"""Provenance (dp_hil/provenance.py) and `dp-hil rerun` of an in-process run folder and of a
campaign cell: made again from the artefact alone, bit for bit when nothing changed; a changed
signal named with its deviation and time; an artefact without what a rerun needs refused by
name, saying what still works."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from dp_hil.campaign.cell import run_cell
from dp_hil.cli import main
from dp_hil.provenance import MISSING, collect, describe, differences, source_hash
from dp_hil.scenario.scenario import load_scenario
from dp_hil.sim.trajectory import Trajectory
from test.paths import SCENARIOS


def test_a_provenance_names_the_code_the_versions_and_the_machine() -> None:
    made = collect("lockstep", "events")
    assert made["source_hash"] == source_hash() and len(made["source_hash"]) == 64
    assert {"python", "numpy", "rclpy", "fastdds"} <= set(made["versions"])
    assert made["versions"]["fastdds"] != "absent"  # the pinned wheel's Fast DDS
    assert made["machine"]["cores"] >= 1 and (made["git"] is None or "commit" in made["git"])
    assert (made["mode"], made["executor"]) == ("lockstep", "events")
    assert differences(made, made) == []
    other = {**made, "source_hash": "0" * 64, "versions": {**made["versions"], "numpy": "1.0"}}
    changed = differences(made, other)
    assert changed[0].startswith("source hash differs") and any("numpy" in c for c in changed)
    assert describe(None) == [MISSING] and len(describe(made)) == 3


def test_a_run_folder_is_made_again_bit_for_bit_and_a_changed_signal_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    argv = ["simulate", str(SCENARIOS / "paper.yaml"), "--duration", "2", "--out", str(run)]
    assert main(argv) == 0
    info = yaml.safe_load((run / "run_info.yaml").read_text())
    assert info["mode"] == "in_process" and info["provenance"]["source_hash"] == source_hash()
    capsys.readouterr()
    assert main(["rerun", str(run)]) == 0
    assert "bit-identical: all" in capsys.readouterr().out
    # the artefact's parameters, not today's scenario file, make it: a 2 s run stays 2 s
    traj = Trajectory.load_npz(str(run / "trajectory.npz"))
    assert traj.t[-1] == pytest.approx(2.0)
    eta = traj.eta.copy()
    eta[50, 1] += 1e-9  # one sample of y, a nanometre off
    replace(traj, eta=eta).save_npz(str(run / "trajectory.npz"))
    assert main(["rerun", str(run)]) == 1
    out = capsys.readouterr().out
    assert "1 of" in out and "y " in out and "at t = 0.500 s" in out


def test_a_campaign_cell_is_made_again_from_its_record(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scn = load_scenario(SCENARIOS / "paper.yaml").with_timing(duration_s=1.0)
    result = run_cell(scn.name, scn.params)
    assert result["ok"] and result["provenance"]["source_hash"] == source_hash()
    cell = tmp_path / "cell.json"
    cell.write_text(json.dumps({"key": "k", "name": scn.name, **result, "params": scn.params}))
    assert main(["rerun", str(cell)]) == 0
    assert "bit-identical" in capsys.readouterr().out
    stored = json.loads(cell.read_text())
    stored["metrics"]["position_rms_m"] *= 1.0 + 1e-6
    cell.write_text(json.dumps(stored))
    assert main(["rerun", str(cell)]) == 1
    assert "position_rms_m" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: d, "neither a bag, a run folder"),
        (lambda d: _old_cell(d), "a campaign cell from before cells kept their parameters"),
    ],
)
def test_an_artefact_without_what_a_rerun_needs_is_refused_by_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], make: object, message: str
) -> None:
    path = make(tmp_path)  # type: ignore[operator]
    assert main(["rerun", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and err.count("\n") == 0


def _old_cell(d: Path) -> Path:
    path = d / "old.json"
    path.write_text(json.dumps({"key": "k", "ok": True, "metrics": {"position_rms_m": 1.0}}))
    return path


def test_the_source_hash_changes_with_a_core(tmp_path: Path) -> None:
    """What the hash covers: a core's file (dp_control) is in it; a file outside the cores'
    directories (the CLI) is not."""
    from dp_hil import provenance

    files = {p.relative_to(provenance.ROOT).parts[0] for d in provenance.SOURCE_DIRS
             for p in (provenance.ROOT / d).rglob("*.py")}  # fmt: skip
    assert {"dp_control", "dp_plant", "dp_observer", "dp_allocation"} <= files
    assert np.all([not str(f).startswith("dp_hil/cli") for f in provenance.SOURCE_FILES])
