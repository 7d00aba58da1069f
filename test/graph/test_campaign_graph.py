"""A campaign cell run through the node graph (`dp-hil campaign --graph N`) equals its
in-process result."""

from __future__ import annotations

from pathlib import Path

import pytest

from dp_hil.cli import main
from test.campaign_specs import TINY, write_spec


@pytest.mark.graph
def test_one_cell_through_the_node_graph_equals_its_in_process_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], domain_id: int
) -> None:
    path = write_spec(tmp_path, TINY)
    args = ["campaign", str(path), "--out", str(tmp_path / "o"), "--domain-id", str(domain_id)]
    assert main([*args, "--graph", "5"]) == 0  # a sea cell with measured sensors
    assert "max |graph - in-process| = " in capsys.readouterr().out
