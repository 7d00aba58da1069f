"""`dp-hil keystore DIR`: a DDS-Security keystore for a dp_hil graph, made with openssl (sros2,
which makes them for ROS 2, is not on PyPI).

The layout is the one rmw_fastrtps reads with ROS_SECURITY_ENABLE=true,
ROS_SECURITY_STRATEGY=Enforce, ROS_SECURITY_KEYSTORE=DIR and `--ros-args --enclave E` (or
ROS_SECURITY_ENCLAVE_OVERRIDE=E): DIR/enclaves/E/ holds identity_ca.cert.pem, cert.pem, key.pem,
permissions_ca.cert.pem, governance.p7s and permissions.p7s. One CA (DIR/private/ca.key.pem, a
P-256 key) signs the identities and the two documents.

Enclaves:
- GRAPH (/dp_hil): the graph's nodes, the recorder and the launcher: publish and subscribe any
  topic of the domain range;
- MONITOR (/dp_hil/monitor): may read every topic, but publish only what rcl itself needs
  (rosout, parameter events, discovery info, service replies): a ground station that cannot
  command the thrusters.
Governance: no unauthenticated participant may join; discovery, liveliness and data encrypted;
read and write access control on every topic. The wheel's Fast DDS has no security libraries;
docs/security.md says how to build one that has and what a run with this keystore showed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

GRAPH = "/dp_hil"
MONITOR = "/dp_hil/monitor"
DOMAINS = (0, 232)  # every domain id Fast DDS's port mapping allows
VALID = ("2026-01-01T00:00:00", "2036-01-01T00:00:00")
CA_SUBJECT = "/CN=dp_hil keystore CA"
# what rcl and the rmw publish for any node (DDS topic names: rt/ topics, rr/ service replies)
RCL_TOPICS = ("rt/rosout", "rt/parameter_events", "ros_discovery_info", "rr/*")


@dataclass(frozen=True)
class Enclave:
    name: str
    publish: tuple[str, ...]
    subscribe: tuple[str, ...]


ENCLAVES = (
    Enclave(GRAPH, ("*",), ("*",)),
    Enclave(MONITOR, RCL_TOPICS, ("*",)),
)

GOVERNANCE = f"""<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>{DOMAINS[0]}</min><max>{DOMAINS[1]}</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"""


def subject(enclave: str) -> str:
    """The identity certificate's subject of an enclave (as sros2 names them)."""
    return f"CN={enclave}"


def _subj_arg(enclave: str) -> str:
    """subject() for `openssl -subj` (where / separates fields unless escaped)."""
    return "/" + subject(enclave).replace("/", "\\/")


def permissions_xml(enclave: Enclave) -> str:
    def topics(names: tuple[str, ...]) -> str:
        return "".join(f"<topic>{n}</topic>" for n in names)

    return f"""<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{enclave.name}">
      <subject_name>{subject(enclave.name)}</subject_name>
      <validity><not_before>{VALID[0]}</not_before><not_after>{VALID[1]}</not_after></validity>
      <allow_rule>
        <domains><id_range><min>{DOMAINS[0]}</min><max>{DOMAINS[1]}</max></id_range></domains>
        <publish><topics>{topics(enclave.publish)}</topics></publish>
        <subscribe><topics>{topics(enclave.subscribe)}</topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"""


def _openssl(*args: str, cwd: Path) -> None:
    out = subprocess.run(["openssl", *args], cwd=cwd, capture_output=True, text=True)
    if out.returncode != 0:
        why = (out.stderr.strip().splitlines() or [f"exit code {out.returncode}"])[-1]
        raise RuntimeError(f"openssl {args[0]} failed: {why}")


def _sign(document: Path, ca: Path, key: Path) -> Path:
    """S/MIME-signed copy (.p7s) of an XML document, as DDS-Security reads them."""
    signed = document.with_suffix(".p7s")
    _openssl(
        "smime", "-sign", "-text", "-in", str(document), "-out", str(signed),
        "-signer", str(ca), "-inkey", str(key), cwd=document.parent,
    )  # fmt: skip
    return signed


def create(root: Path, enclaves: tuple[Enclave, ...] = ENCLAVES) -> list[Path]:
    """Write the keystore under root (which must not exist yet); returns the enclave dirs."""
    if shutil.which("openssl") is None:
        raise RuntimeError("openssl is not on PATH (Debian: apt install openssl)")
    if root.exists():
        raise FileExistsError(f"{root} exists; a keystore is written into a new directory")
    private, public, enclaves_dir = root / "private", root / "public", root / "enclaves"
    for d in (private, public, enclaves_dir):
        d.mkdir(parents=True)
    private.chmod(0o700)
    ca_key, ca_cert = private / "ca.key.pem", public / "ca.cert.pem"
    _openssl("ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", str(ca_key), cwd=root)
    _openssl(
        "req", "-x509", "-new", "-key", str(ca_key), "-out", str(ca_cert), "-days", "3650",
        "-sha256", "-subj", CA_SUBJECT, cwd=root,
    )  # fmt: skip
    governance = enclaves_dir / "governance.xml"
    governance.write_text(GOVERNANCE)
    _sign(governance, ca_cert, ca_key)
    made = []
    for enclave in enclaves:
        d = enclaves_dir / enclave.name.strip("/")
        d.mkdir(parents=True)
        key, csr, cert = d / "key.pem", d / "req.csr", d / "cert.pem"
        _openssl("ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", str(key), cwd=d)
        key.chmod(0o600)
        subj = _subj_arg(enclave.name)
        _openssl("req", "-new", "-key", str(key), "-out", str(csr), "-subj", subj, cwd=d)
        _openssl(
            "x509", "-req", "-in", str(csr), "-CA", str(ca_cert), "-CAkey", str(ca_key),
            "-CAcreateserial", "-out", str(cert), "-days", "3650", "-sha256", cwd=d,
        )  # fmt: skip
        csr.unlink()
        for name in ("identity_ca.cert.pem", "permissions_ca.cert.pem"):
            shutil.copyfile(ca_cert, d / name)
        shutil.copyfile(governance.with_suffix(".p7s"), d / "governance.p7s")
        permissions = d / "permissions.xml"
        permissions.write_text(permissions_xml(enclave))
        _sign(permissions, ca_cert, ca_key)
        made.append(d)
    return made


def secure_environment(keystore: Path, enclave: str = GRAPH) -> dict[str, str]:
    """What every process of a secure graph needs (rmw_fastrtps reads it at rclpy.init)."""
    return {
        "ROS_SECURITY_ENABLE": "true",
        "ROS_SECURITY_STRATEGY": "Enforce",
        "ROS_SECURITY_KEYSTORE": str(keystore.resolve()),
        "ROS_SECURITY_ENCLAVE_OVERRIDE": enclave,
    }


NO_SECURITY = "doesn't have the security libraries"
# the probe: one node created with security enforced, in a process of the python that will run
PROBE = (
    "import rclpy\n"
    "rclpy.init()\n"
    "node = rclpy.create_node('dp_hil_security_probe')\n"
    "node.destroy_node()\n"
    "rclpy.shutdown()\n"
)


def middleware_problem(keystore: Path, python: str = sys.executable) -> str:
    """Why this python's middleware cannot run a graph under DDS-Security with the keystore
    ("" if it can): a process of it creates one node with security enforced."""
    env = {**os.environ, **secure_environment(keystore)}
    try:
        probe = subprocess.run(
            [python, "-c", PROBE], env=env, capture_output=True, text=True, timeout=60
        )
    except subprocess.TimeoutExpired:
        return "the security probe (one node with security enforced) did not finish in 60 s"
    if probe.returncode == 0:
        return ""
    if NO_SECURITY in probe.stderr:
        return (
            "this Fast DDS has no security libraries (the PyPI wheel's is built without "
            "-DSECURITY=ON): build a secure one into a scratch venv with "
            "tools/secure_middleware.sh (docs/security.md) and run that venv's dp-hil"
        )
    lines = [line for line in probe.stderr.splitlines() if line.strip()]
    return "the security probe failed: " + (lines[-1] if lines else f"exit {probe.returncode}")
