"""DDS-Security: the keystore `dp-hil keystore` makes, and (with a Fast DDS built with security,
tools/secure_middleware.sh) a graph that strangers can neither read nor command."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dp_hil.graph.keystore import ENCLAVES, GRAPH, MONITOR, RCL_TOPICS, create, subject

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "scenarios" / "paper.yaml"
SECURE_PYTHON = os.environ.get("DP_HIL_SECURE_PYTHON", "")
FILES = (
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
)

needs_openssl = pytest.mark.skipif(shutil.which("openssl") is None, reason="no openssl on PATH")


def _openssl(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["openssl", *args], capture_output=True, text=True)


@needs_openssl
def test_the_keystore_has_what_rmw_fastrtps_reads_signed_by_its_ca(tmp_path: Path) -> None:
    root = tmp_path / "keystore"
    made = create(root)
    ca = str(root / "public" / "ca.cert.pem")
    assert [p.relative_to(root / "enclaves").as_posix() for p in made] == [
        e.name.strip("/") for e in ENCLAVES
    ]
    for enclave, d in zip(ENCLAVES, made, strict=True):
        for name in FILES:
            assert (d / name).is_file(), f"{enclave.name}: {name}"
        assert (d / "key.pem").stat().st_mode & 0o077 == 0  # the private key is the owner's
        assert _openssl("verify", "-CAfile", ca, str(d / "cert.pem")).returncode == 0
        cert_subject = _openssl("x509", "-in", str(d / "cert.pem"), "-noout", "-subject")
        assert enclave.name in cert_subject.stdout
        for doc in ("governance.p7s", "permissions.p7s"):
            verified = _openssl("smime", "-verify", "-in", str(d / doc), "-CAfile", ca, "-text")
            assert verified.returncode == 0, verified.stderr
        permissions = (d / "permissions.xml").read_text()
        assert f"<subject_name>{subject(enclave.name)}</subject_name>" in permissions
        assert "<default>DENY</default>" in permissions
    monitor = (root / "enclaves" / MONITOR.strip("/") / "permissions.xml").read_text()
    publish = monitor.split("<publish>")[1].split("</publish>")[0]
    assert "rt/cs2" not in publish and "<topic>*</topic>" not in publish
    assert all(f"<topic>{t}</topic>" in publish for t in RCL_TOPICS)
    governance = (root / "enclaves" / "governance.xml").read_text()
    assert "<allow_unauthenticated_participants>false" in governance
    with pytest.raises(FileExistsError):
        create(root)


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


def test_run_secure_without_a_secure_middleware_is_one_line_exit_2_before_any_process(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`dp-hil run --secure` with the wheel's Fast DDS: the probe finds no security libraries;
    one line saying how to get them, exit 2, no node started (the keystore it made is kept)."""
    if SECURE_PYTHON and Path(sys.executable).resolve() == Path(SECURE_PYTHON).resolve():
        pytest.skip("this python's middleware has security")
    from dp_hil.cli import main

    out = tmp_path / "run"
    assert main(["run", str(PAPER), "--secure", "--out", str(out), "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--secure: this Fast DDS has no security libraries" in err[0], err
    assert "tools/secure_middleware.sh" in err[0]
    assert (out / "keystore" / "enclaves" / "dp_hil" / "cert.pem").is_file()
    assert not (out / "logs").exists()  # nothing was started
