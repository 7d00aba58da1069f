"""A real small disk for the disk-full tests: a tmpfs of a few MiB (needs root, as CI runs; the
test is skipped with the reason otherwise), and ways to fill it."""

import shutil
import subprocess
from pathlib import Path

import pytest


def mount_small_disk(where: Path, size_kib: int) -> None:
    where.mkdir(parents=True, exist_ok=True)
    out = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size_kib}k", "tmpfs", str(where)],
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({out.stderr.strip() or out.returncode})")


def fill(disk: Path) -> int:
    """Write zeros into disk/filler until the disk refuses; returns the bytes written."""
    written = 0
    with (disk / "filler").open("wb", buffering=0) as f:
        block = bytes(64 * 1024)
        try:
            while True:
                written += f.write(block)
        except OSError:
            pass
    return written


def fill_to(disk: Path, free_bytes: int) -> int:
    """Take room on disk until about free_bytes are left."""
    size = shutil.disk_usage(disk).free - free_bytes
    if size > 0:
        (disk / "ballast").write_bytes(bytes(size))
    return max(size, 0)
