"""Is a chain input fresh? The stamp against the node's clock, and against a clock that does not
step (ROS-free, so the rule has its own unit tests).

A node on the wall clock compares each input's stamp with "now" (`input_stamp_window_s`): an
older one is stale, a newer one from the future. That alone wedges a loop when the wall clock
steps (an NTP step, a VM snapshot restored): every input is then "stale" or "from the future"
for as long as the step, and a step back also makes the samples older than those already taken.
So a stamp is fresh when it is within the window of either clock:

- the wall clock as it reads now (after a machine-wide step the plant re-anchors its stamps to
  it, so they agree again), or
- the steady wall clock: the wall time at the node's start carried on by the monotonic clock,
  which a step does not move (before the plant has re-anchored, or when only this host's clock
  stepped).

Without a step the two are the same clock and the rule is the plain window: a process that was
stopped (SIGSTOP) and resumes still rejects its backlog as stale. A stamp that agrees with the
wall clock but lies further back than the window behind the newest stamp taken starts a new
timeline: the samples' clock was stepped back and re-anchored; the node restarts its ordering
from it instead of waiting until time has caught up with the old stamps.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

STEP_SHOWN_NS = 1_000_000  # the steady clock is named in a reason once the two differ by 1 ms


class Verdict(StrEnum):
    FRESH = "fresh"
    STALE = "stale"
    FUTURE = "future"
    NEW_TIMELINE = "new timeline"  # fresh, and the node restarts its ordering from it


@dataclass
class Freshness:
    """The stamp window of one node: window_ns (0: no check) and the newest stamp taken."""

    window_ns: int
    newest_ns: int | None = None

    def judge(self, stamp_ns: int, wall_ns: int, steady_wall_ns: int) -> tuple[Verdict, str]:
        """The verdict on an input stamped stamp_ns, and its reason when it is not fresh.

        wall_ns: the node's wall clock now; steady_wall_ns: the same clock carried on from the
        node's start by the monotonic clock (equal to wall_ns when the wall clock never stepped).
        """
        w = self.window_ns
        if w <= 0:
            return Verdict.FRESH, ""
        near_wall = abs(stamp_ns - wall_ns) <= w
        if near_wall and self.newest_ns is not None and stamp_ns < self.newest_ns - w:
            return Verdict.NEW_TIMELINE, (
                f"the samples' clock went back {(self.newest_ns - stamp_ns) * 1e-9:.3f} s and "
                "agrees with the wall clock (a clock step, re-anchored)"
            )
        if near_wall or abs(stamp_ns - steady_wall_ns) <= w:
            return Verdict.FRESH, ""
        age = (wall_ns - stamp_ns) * 1e-9
        where = f"the node's clock (window {w * 1e-9:g} s)"
        if abs(steady_wall_ns - wall_ns) > STEP_SHOWN_NS:  # the wall clock has stepped
            where += f", {abs(steady_wall_ns - wall_ns) * 1e-9:.3f} s from its steady clock"
        if age > 0:
            return Verdict.STALE, f"stale: stamped {age:.3f} s before {where}"
        return Verdict.FUTURE, f"stamped {-age:.3f} s in the future of {where}"

    def taken(self, stamp_ns: int, verdict: Verdict) -> None:
        """An input with this stamp was accepted."""
        if verdict is Verdict.NEW_TIMELINE or self.newest_ns is None:
            self.newest_ns = stamp_ns
        else:
            self.newest_ns = max(self.newest_ns, stamp_ns)


@dataclass
class SteadyWall:
    """The wall clock carried on by the monotonic clock from an anchor (ns): what the wall clock
    would read had it never stepped. offset_ns: what the wall clock has moved against it."""

    wall_anchor_ns: int
    monotonic_anchor_ns: int

    def now(self, monotonic_ns: int) -> int:
        return self.wall_anchor_ns + (monotonic_ns - self.monotonic_anchor_ns)

    def offset_ns(self, wall_ns: int, monotonic_ns: int) -> int:
        return wall_ns - self.now(monotonic_ns)
