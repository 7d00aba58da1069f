"""When two samples are too far apart to integrate across (ROS-free; the observer and the
controller restart their estimators and adaptive states after a gap instead)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class GapDetector:
    """Samples further apart than max_gap_periods sample periods are a gap. The period is
    known (the observer's: 1 / rate_hz) or learnt as the shortest step seen (the controller's:
    it has no rate of its own to trust), and until then nothing is a gap."""

    max_gap_periods: int
    period_ns: int | None = None

    def is_gap(self, last_ns: int | None, stamp_ns: int) -> bool:
        if last_ns is None or self.period_ns is None:
            return False
        return stamp_ns - last_ns > self.max_gap_periods * self.period_ns

    def learn(self, step_ns: int) -> None:
        """A step that was no gap: the period is the shortest such step."""
        if step_ns > 0:
            self.period_ns = step_ns if self.period_ns is None else min(self.period_ns, step_ns)

    def periods(self, step_ns: int) -> float:
        """A step in sample periods (for the message about it)."""
        return step_ns / self.period_ns if self.period_ns else float("nan")
