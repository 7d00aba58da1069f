"""What the tests of a command's stop share: its process group empties."""

from __future__ import annotations

import os
import time


def group_ends(pgid: int, within_s: float = 15.0) -> bool:
    """Whether every process of the group `pgid` (a command started in its own session, its
    workers and their resource tracker) has ended within `within_s`."""
    deadline = time.monotonic() + within_s
    while True:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.2)
