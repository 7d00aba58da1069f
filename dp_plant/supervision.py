"""What keeps the realtime plant honest, as small ROS-free pieces the plant node wires up (each
has its own unit tests): the thrust command watchdog, the sample schedule with its catch-up, the
wall clock's drift from the schedule, and the loop's latency figures.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from dp_common.arrays import FloatArray
from dp_plant.params import TimeoutAction

STATS_WINDOW = 10_000  # latency percentiles over the last this many samples (100 s at 100 Hz)


@dataclass
class CommandWatchdog:
    """Periods in a row without a valid thrust command: the last command is held, from the
    limit-th period on the action is taken (zero thrust: the safe state) until one comes."""

    limit: int
    action: TimeoutAction
    missing: int = 0  # periods in a row without a valid command
    events: int = 0  # times it fired
    steps: int = 0  # periods it was in force

    def missed(self, held: FloatArray) -> tuple[FloatArray, bool]:
        """The thrust for a period without a valid command, and whether it fired just now."""
        self.missing += 1
        if self.missing < self.limit:
            return held, False
        self.steps += 1
        fired = self.missing == self.limit
        self.events += fired
        thrust = held if self.action == TimeoutAction.HOLD else np.zeros_like(held)
        return thrust, fired

    def command_came(self) -> int:
        """A valid command for this period: the periods it had fired for (0: it had not)."""
        lost = self.missing if self.tripped else 0
        self.missing = 0
        return lost

    @property
    def tripped(self) -> bool:
        return self.missing >= self.limit


@dataclass
class Schedule:
    """The realtime sample schedule: the tick that ends sample k is due at start + (k - k0 + 1)
    dt on the monotonic clock; a stretch begins when the schedule starts or resumes."""

    dt: float
    start: float = 0.0  # monotonic time the stretch began
    k0: int = 0  # the sample in progress then

    def begin(self, now: float, k: int) -> None:
        self.start, self.k0 = now, k

    def late_ms(self, now: float, k: int) -> float:
        """How late the tick ending sample k is [ms]."""
        return (now - self.start - (k - self.k0 + 1) * self.dt) * 1e3

    def behind(self, now: float, k: int) -> int:
        """Whole periods whose ticks never came (the process stalled; the timer skips them)."""
        return math.floor((now - self.start) / self.dt) - 1 - (k - self.k0)

    def catch_up(self, periods: int, max_s: float) -> int:
        """Of `periods` missed, how many to integrate at once (at most max_s of them); the
        schedule moves by the rest (time jumps instead)."""
        done = min(periods, round(max_s / self.dt))
        self.start += (periods - done) * self.dt
        return done


def lateness_bounds_ms(period_s: float) -> tuple[float, float]:
    """The classes ROS 2's performance tools count a loop's latency in: late above
    min(0.2 period, 5 ms), too late above min(period, 50 ms) [ms]."""
    period_ms = 1e3 * period_s
    return min(0.2 * period_ms, 5.0), min(period_ms, 50.0)


class Window:
    """The last `size` numbers, in a preallocated array: its percentiles are taken without
    first copying a deque into an array (that copy of 10,000 was 0.6 ms, twice a second, in
    the plant's report: a 200 Hz loop missed its deadline every second)."""

    def __init__(self, size: int = STATS_WINDOW) -> None:
        self._values = np.empty(size)
        self._next = 0
        self._filled = 0

    def append(self, value: float) -> None:
        self._values[self._next] = value
        self._next = (self._next + 1) % self._values.size
        self._filled = min(self._filled + 1, self._values.size)

    def extend(self, values: Iterable[float]) -> None:
        for value in values:
            self.append(value)

    def __len__(self) -> int:
        return self._filled

    def values(self) -> FloatArray:
        """The numbers held, in no particular order (a view: read, do not keep)."""
        return self._values[: self._filled]


@dataclass
class LatencyStats:
    """State k out -> command k in [ms] over the last STATS_WINDOW samples (max: whole run), the
    ticks' lateness, and over the whole run the commands late and too late for the period
    (`lateness_bounds_ms`; the two are disjoint: a too late one is not also counted late)."""

    period_s: float = math.inf
    latencies: Window = field(default_factory=Window)
    lateness: Window = field(default_factory=Window)
    count: int = 0
    max_ms: float = 0.0
    late: int = 0
    too_late: int = 0
    bounds_ms: tuple[float, float] = field(init=False)  # late, too late: of the period, once

    def __post_init__(self) -> None:
        self.bounds_ms = lateness_bounds_ms(self.period_s)

    def add(self, ms: float) -> None:
        self.latencies.append(ms)
        self.count += 1
        self.max_ms = max(self.max_ms, ms)
        late_ms, too_late_ms = self.bounds_ms
        if ms > too_late_ms:
            self.too_late += 1
        elif ms > late_ms:
            self.late += 1

    def figures(self) -> dict[str, float]:
        if not self.latencies:
            return {}
        p50, p99 = np.percentile(self.latencies.values(), [50, 99]).tolist()
        out = {"latency_p50_ms": p50, "latency_p99_ms": p99, "latency_max_ms": self.max_ms}
        if self.lateness:
            late = self.lateness.values()
            out["tick_late_p99_ms"] = float(np.percentile(late, 99))
            out["tick_late_max_ms"] = float(late.max())
        return out


@dataclass
class SentSamples:
    """When each recent sample went out (by its stamp), for the latency of its command."""

    keep: int = 100
    sent: dict[int, float] = field(default_factory=dict)
    order: deque[int] = field(default_factory=deque)

    def add(self, stamp: int, now: float) -> None:
        self.sent[stamp] = now
        self.order.append(stamp)
        if len(self.order) > self.keep:
            self.sent.pop(self.order.popleft(), None)

    def answered(self, stamp: int, now: float) -> float | None:
        """The latency [ms] of the command for stamp (once; None if not a recent sample)."""
        sent = self.sent.pop(stamp, None)
        return None if sent is None else (now - sent) * 1e3

    def __contains__(self, stamp: int) -> bool:
        return stamp in self.sent

    def when(self, stamp: int) -> float | None:
        return self.sent.get(stamp)


CENTISECOND_NS = 10_000_000


def on_centiseconds(ns: int) -> int:
    """ns down to a whole centisecond (the time resolution of NMEA 0183 sentences)."""
    return ns - ns % CENTISECOND_NS


def drift_ns(wall_ns: int, scheduled_ns: int, limit_s: float) -> int:
    """How far the wall clock is from the sample schedule when that exceeds limit_s (a step of
    the clock, or a schedule moved after a long stall), else 0: the stamps re-anchor by it."""
    drift = wall_ns - scheduled_ns
    return drift if abs(drift) > limit_s * 1e9 else 0
