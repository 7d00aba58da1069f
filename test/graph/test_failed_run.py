"""A graph run that fails keeps its logs and is marked as failed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dp_hil.cli.common import FAILED_MARK
from test.paths import ROOT, SCENARIOS

PAPER = SCENARIOS / "paper.yaml"


@pytest.mark.graph
def test_a_failed_run_keeps_its_logs_and_is_marked(tmp_path: Path) -> None:
    # the recorder refuses a bag directory that is not empty: the run fails at bring-up
    out = tmp_path / "run"
    (out / "bag").mkdir(parents=True)
    (out / "bag" / "someone_elses.mcap").write_bytes(b"keep me")
    cmd = [sys.executable, "-m", "dp_hil", "run", str(PAPER), "--duration", "1", "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 1
    assert "recorder refused to configure" in done.stderr
    assert f"marked {FAILED_MARK}" in done.stderr
    mark = (out / FAILED_MARK).read_text()
    assert "did not finish" in mark and "recorder" in mark
    assert (out / "logs" / "recorder.log").is_file()
    assert (out / "bag" / "someone_elses.mcap").read_bytes() == b"keep me"  # never overwritten
