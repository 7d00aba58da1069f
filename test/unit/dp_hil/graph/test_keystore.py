"""DDS-Security's keystore (`dp-hil keystore`, dp_hil.graph.keystore): what rmw_fastrtps reads,
signed by its CA; `dp-hil run --secure` without a secure Fast DDS refused before any process."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from dp_hil.graph.keystore import ENCLAVES, MONITOR, RCL_TOPICS, create, subject
from test.paths import ROOT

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
