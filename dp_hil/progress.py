"""A progress line for long commands (campaign cells, variants, baselines): items done / total
and the ETA, one rewritten line with a bar on a terminal, plain lines every few seconds (and on
every failure) otherwise, so a log or a CI run sees it too."""

from __future__ import annotations

import time
from typing import TextIO

PLAIN_EVERY_S = 5.0


class Progress:
    def __init__(
        self, total: int, done: int, stream: TextIO, what: str, unit: str = "cells"
    ) -> None:
        self.total, self.done, self.stream = total, done, stream
        self.what, self.unit = what, unit
        self.tty = stream.isatty()
        self.start, self.first, self._last = time.monotonic(), done, 0.0

    def update(self, label: str, ok: bool, count: int = 1) -> None:
        """count items done (a batch) with label; ok: all of them succeeded."""
        self.done += count
        now = time.monotonic()
        rate = (self.done - self.first) / max(now - self.start, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        status = "" if ok else " FAILED"
        if self.tty:
            width = 30
            filled = int(width * self.done / max(self.total, 1))
            self.stream.write(
                f"\r{self.what} [{'#' * filled}{'.' * (width - filled)}] "
                f"{self.done}/{self.total} {self.unit}, ETA {eta:5.0f} s{status}   "
            )
            if self.done >= self.total:
                self.stream.write("\n")
        elif not ok or now - self._last > PLAIN_EVERY_S or self.done >= self.total:
            self._last = now
            self.stream.write(
                f"{self.what}: {self.done}/{self.total} {self.unit}, ETA {eta:.0f} s "
                f"({label}{status})\n"
            )
        self.stream.flush()
