"""What several commands do with a scenario: load it with the command's timing, and say when
its steady disturbance cannot be held; a long command stopped by a signal."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from dp_hil.scenario.scenario import Scenario, load_scenario

FAILED_MARK = "FAILED.txt"  # in a run's folder: the run did not finish, and why


def load(args: argparse.Namespace) -> Scenario:
    """args.scenario with --duration / --rate-hz (when the command has them), checked."""
    scn = load_scenario(args.scenario).with_timing(
        getattr(args, "duration", None), getattr(args, "rate_hz", None)
    )
    check_feasibility(scn, getattr(args, "strict", False))
    return scn


def check_feasibility(scn: Scenario, strict: bool) -> None:
    """Warn (error with strict) if the steady disturbance cannot be held within the limits."""
    for label, cfg, report in scn.feasibility():
        if not report.feasible:
            text = f"steady disturbance cannot be held ({label}): "
            text += report.describe(cfg.thruster_names)
            if strict:
                raise ValueError(text)
            print(f"warning: {text}", file=sys.stderr)


class Interrupt:
    """What `interruptible` yields: the signal that came (0: none). Its KeyboardInterrupt can be
    swallowed where Python ignores exceptions (a weakref callback, a __del__: "Exception
    ignored in ..."); check() raises it again at a safe point, and the block's end does."""

    def __init__(self) -> None:
        self.signum = 0

    def check(self) -> None:
        if self.signum:
            raise KeyboardInterrupt


@contextmanager
def interruptible() -> Iterator[Interrupt]:
    """SIGINT and SIGTERM raise KeyboardInterrupt inside (so `finally` closes the workers), also
    where the shell started the command with SIGINT ignored (a background job); one that was
    swallowed ends the block all the same."""
    asked = Interrupt()

    def interrupt(signum: int, frame: Any) -> None:
        asked.signum = signum
        raise KeyboardInterrupt

    unraisable = sys.unraisablehook

    def swallowed(what: Any) -> None:
        """A KeyboardInterrupt Python could not raise: kept in `asked`, not printed as an
        ignored exception's traceback."""
        if not isinstance(what.exc_value, KeyboardInterrupt):
            unraisable(what)

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    sys.unraisablehook = swallowed
    try:
        yield asked
        asked.check()
    finally:
        sys.unraisablehook = unraisable
        for sig, handler in previous.items():
            signal.signal(sig, handler)
