"""Where a result came from: the code (dp_hil's version, the git commit and whether the tree was
dirty, a hash of the source the numbers come from), the versions it ran on (Python, numpy,
rclpy, Fast DDS and its rmw), how it ran (mode, executor) and the machine (cores, OS).

Every run folder (`run_info.yaml`, with the run's parameters), bag (the same run_info in its
MCAP metadata `dp_hil`, written when the bag is opened) and campaign cell result carries it, so
a rerun can say exactly what changed when its numbers do not agree (`differences`).
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import subprocess
import sys
from collections.abc import Mapping
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RUN_INFO = "run_info.yaml"  # a run folder's: the scenario, mode, parameters and provenance
# the source a run's numbers come from: the cores, the loop, the metrics, the scenario's reading
SOURCE_DIRS = ("dp_common", "dp_plant", "dp_observer", "dp_control", "dp_allocation", "dp_hil/sim")
SOURCE_FILES = ("dp_hil/scenario/scenario.py", "dp_hil/campaign/cell.py")
# distribution -> the name it is given in a provenance
PACKAGES = {
    "numpy": "numpy",
    "ros-jazzy-rclpy": "rclpy",
    "ros-fastrtps": "fastdds",
    "ros-rmw-fastrtps-cpp": "rmw_fastrtps_cpp",
    "mcap": "mcap",
}


@functools.cache
def source_hash() -> str:
    """SHA-256 of the source the numbers come from (file names and contents, in order)."""
    digest = hashlib.sha256()
    files = sorted(
        p for d in SOURCE_DIRS for p in (ROOT / d).rglob("*.py") if "__pycache__" not in p.parts
    )
    files += [ROOT / f for f in SOURCE_FILES if (ROOT / f).exists()]
    for path in files:
        digest.update(str(path.relative_to(ROOT)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist, name in PACKAGES.items():
        try:
            out[name] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


@functools.cache
def git() -> dict[str, Any] | None:
    """The commit of the source tree and whether it differs from it, when it is a git work
    tree (None otherwise: an installed copy)."""
    if not (ROOT / ".git").exists():
        return None
    try:
        commit = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True,
            check=True, timeout=10,
        ).stdout.strip()  # fmt: skip
        status = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, check=True, timeout=10,
        ).stdout  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": bool(status.strip())}


def machine() -> dict[str, Any]:
    return {
        "cores": os.cpu_count(),
        "os": platform.platform(),
        "cpu": platform.machine(),
        "host": platform.node(),
    }


def collect(mode: str, executor: str | None = None) -> dict[str, Any]:
    """This process's provenance for a run in `mode` (in_process, lockstep, realtime, ...)."""
    try:
        version = metadata.version("dp_hil")
    except metadata.PackageNotFoundError:
        version = "unknown"
    return {
        "dp_hil": version,
        "git": git(),
        "source_hash": source_hash(),
        "versions": versions(),
        "mode": mode,
        "executor": executor,
        "machine": machine(),
        "argv": list(sys.argv),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def differences(recorded: Mapping[str, Any], now: Mapping[str, Any]) -> list[str]:
    """What differs between two provenances that can change the numbers: the source hash, the
    commit (and dirtiness), the versions, the mode and the executor; one line each."""
    out = []
    if recorded.get("source_hash") != now.get("source_hash"):
        out.append(
            f"source hash differs: {str(recorded.get('source_hash'))[:12]} recorded, "
            f"{str(now.get('source_hash'))[:12]} now (the cores', loop's or metrics' source)"
        )
    was, is_ = recorded.get("git") or {}, now.get("git") or {}
    if was.get("commit") != is_.get("commit"):
        out.append(f"git commit: {was.get('commit')} recorded, {is_.get('commit')} now")
    if bool(was.get("dirty")) != bool(is_.get("dirty")):
        out.append(
            f"work tree dirty: {bool(was.get('dirty'))} recorded, {bool(is_.get('dirty'))} now"
        )
    old, new = recorded.get("versions") or {}, now.get("versions") or {}
    for name in sorted(set(old) | set(new)):
        if old.get(name) != new.get(name):
            out.append(f"{name}: {old.get(name, 'absent')} recorded, {new.get(name, 'absent')} now")
    for key in ("mode", "executor"):
        if None not in (recorded.get(key), now.get(key)) and recorded.get(key) != now.get(key):
            out.append(f"{key}: {recorded.get(key)} recorded, {now.get(key)} now")
    return out


def of_run_info(metadata_: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """A bag's run_info (its MCAP metadata `dp_hil`) and the provenance in it (None: a bag from
    before provenance was kept, or not recorded by dp_hil)."""
    import yaml

    text = (metadata_.get("dp_hil") or {}).get("run_info", "") or ""
    info = yaml.safe_load(text) or {}
    found = info.get("provenance") if isinstance(info, dict) else None
    return (info if isinstance(info, dict) else {}), (found if isinstance(found, dict) else None)


MISSING = (
    "no provenance (recorded before dp_hil kept one, or not by a dp_hil graph): analyze and "
    "replay still work; rerun needs the run's parameters and its provenance"
)


def describe(found: Mapping[str, Any] | None) -> list[str]:
    """A provenance as a few lines to print."""
    if found is None:
        return [MISSING]
    commit = found.get("git") or {}
    where = (
        f"git {str(commit.get('commit'))[:12]}{' (dirty)' if commit.get('dirty') else ''}"
        if commit
        else "no git tree"
    )
    vers = ", ".join(f"{k} {v}" for k, v in (found.get("versions") or {}).items())
    box = found.get("machine") or {}
    return [
        f"dp_hil {found.get('dp_hil')}, {where}, source {str(found.get('source_hash'))[:12]}",
        f"mode {found.get('mode')}, executor {found.get('executor')}; {vers}",
        f"machine: {box.get('cores')} cores, {box.get('os')}; made {found.get('created')}",
    ]
