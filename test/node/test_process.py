"""A node process (dp_hil.ros.process): bad parameters or a bad params file end it in one line
with exit code 2."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import pytest


def test_node_executable_exits_2_on_an_invalid_parameter() -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "dp_control.controller_node",
            "--ros-args",
            "-p",
            "gains.K1:=[0.2, 2.0, 2.0]",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert "invalid parameter: controller: parameter gains.K1: K1 violates" in out.stderr


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("/**:\n  ros__parameters:\n    rate_hzz: 50.0\n", "unknown parameter(s) ['rate_hzz']"),
        ("/**:\n  ros__parameters:\n    rate_hz: [1\n", "not valid YAML (line 4: expected ','"),
        ("/**:\n  ros__parameters:\n    rate_hz: true\n", "expecting type 'DOUBLE': rate_hz"),
        ("/**:\n  ros__parameters:\n    rate_hz: 3000.0\n", "out of range Min: 1.0, Max: 1000.0"),
    ],
)
def test_a_node_refuses_a_bad_params_file_in_one_line_exit_2(
    tmp_path: Any, text: str, message: str
) -> None:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    out = subprocess.run(
        [sys.executable, "-m", "dp_plant.plant_node", "--ros-args", "--params-file", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    ours = [line for line in out.stderr.splitlines() if line.startswith("[dp_hil]")]
    assert len(ours) == 1 and message in ours[0], out.stderr
    assert "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr  # nothing else either
