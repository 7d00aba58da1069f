"""DDS-Security with a Fast DDS built with security (tools/secure_middleware.sh): a graph that
strangers can neither read nor command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dp_hil.graph.keystore import GRAPH, MONITOR, create
from test.paths import ROOT

PAPER = ROOT / "config" / "scenarios" / "paper.yaml"
SECURE_PYTHON = os.environ.get("DP_HIL_SECURE_PYTHON", "")


def _secure_env(keystore: Path, enclave: str, domain_id: int) -> dict[str, str]:
    # not this venv's library path: the wheels' bootstrap would keep it for the other python
    # (it re-execs only without its guard variable) and load the wheel's Fast DDS
    clean = {
        k: v
        for k, v in os.environ.items()
        if k not in ("LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE")
    }
    return dict(
        clean,
        ROS_SECURITY_ENABLE="true",
        ROS_SECURITY_STRATEGY="Enforce",
        ROS_SECURITY_KEYSTORE=str(keystore),
        ROS_SECURITY_ENCLAVE_OVERRIDE=enclave,
        ROS_DOMAIN_ID=str(domain_id),
        PYTHONPATH=str(ROOT),
    )


@pytest.mark.graph
@pytest.mark.skipif(
    not SECURE_PYTHON,
    reason="needs DP_HIL_SECURE_PYTHON: a python whose Fast DDS has the security libraries "
    "(the wheel's has not; tools/secure_middleware.sh builds one, docs/security.md)",
)
def test_under_dds_security_a_stranger_can_neither_read_the_pose_nor_command(
    tmp_path: Path, domain_id: int
) -> None:
    """The paper scenario in realtime with every process in enclave /dp_hil (Enforce): a
    process without credentials (the wheel's Fast DDS) and one with an identity of another CA
    see no node, receive no pose, and no reader takes their commands; a /dp_hil/monitor
    identity reads the pose but may not create a thrust/command writer."""
    keystore, forged = tmp_path / "keystore", tmp_path / "forged"
    create(keystore)
    create(forged)
    run = subprocess.Popen(
        [SECURE_PYTHON, "-m", "dp_hil", "run", str(PAPER), "--mode", "realtime", "--rate-hz",
         "20", "--duration", "16", "--out", str(tmp_path / "run"), "--quiet", "--json"],
        env=_secure_env(keystore, GRAPH, domain_id),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )  # fmt: skip
    time.sleep(6.0)  # the graph is up (authentication handshakes take a few seconds)
    ns = "/cs2"
    intruders = {
        "no credentials": subprocess.Popen(
            [sys.executable, "-m", "test.intruder", ns, "6"],
            env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)),
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        ),
        "another CA": subprocess.Popen(
            [SECURE_PYTHON, "-m", "test.intruder", ns, "6"],
            env=_secure_env(forged, GRAPH, domain_id),
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        ),
        "monitor": subprocess.Popen(
            [SECURE_PYTHON, "-m", "test.intruder", ns, "6"],
            env=_secure_env(keystore, MONITOR, domain_id),
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        ),
    }  # fmt: skip
    seen = {}
    for name, proc in intruders.items():
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, f"{name}: {err[-2000:]}"
        seen[name] = json.loads(out.strip().splitlines()[-1])
    out, err = run.communicate(timeout=120)
    assert run.returncode == 0, err[-3000:]
    metrics = json.loads(out)
    for name in ("no credentials", "another CA"):
        s = seen[name]
        assert s["received"] == {"sensors/pose": 0, "state/pose": 0}, (name, s)
        assert s["readers"] == 0 and s["sent"] > 50, (name, s)
        assert s["seen"] == ["/elsewhere/intruder"], (name, s)  # the graph is invisible
    monitor = seen["monitor"]
    assert monitor["received"]["state/pose"] > 50 and monitor["refused"]
    assert monitor["sent"] == 0
    assert metrics["final_position_error_m"] < 0.2  # the graph itself worked
