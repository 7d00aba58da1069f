"""The control side's reading of a real vessel's NMEA 0183 (ROS-free): sentences in, position
and heading samples in the local frame of a datum out, each with the covariance it states, and
every bad input counted, never passed on.

A sample is one GNSS cycle (GGA, with GST's position std when it comes, else HDOP times the
fix type's range error) paired with the gyro's heading (HDT) that follows it. Refused and
counted: a sentence that does not parse or whose checksum fails (`malformed`, `checksum`), a
fix of quality 0 or a void RMC (`no_fix`: the sample is sent on as "no fix", as the sensor
model's dropout), a position that jumps further than a vessel can move since the last fix
(`jump`: `max_speed_mps` times the time between them plus 5 std), a position frozen for
`frozen_after` fixes in a row (`frozen`: a receiver repeating its last fix), a heading that is
not a finite angle. Nothing refused ever becomes a number for the estimator: its sample is a
sample without a fix.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from datetime import UTC, date, datetime, time, timedelta

import pynmea2

from dp_common.gnss import UERE_M, Datum

RESOLUTION_M = 1852.0e-7  # GGA's 1e-7 minutes of latitude
COUNTS = ("accepted", "malformed", "checksum", "no_fix", "jump", "frozen", "bad_heading")


@dataclass(frozen=True)
class Checks:
    max_speed_mps: float = 10.0  # faster than any DP vessel moves (at its own scale)
    frozen_after: int = 5  # fixes with the very same position in a row
    default_std_m: float = 1.0  # a fix without GST or HDOP


@dataclass(frozen=True)
class Sample:
    """One position and heading sample: t [s] since the first one, north, east [m] and heading
    [rad] in the datum's local frame with their std (None: no fix this sample), and the UTC time
    the receiver gives it (None until a sentence with the date, RMC or ZDA, has come)."""

    t: float
    eta: tuple[float, float, float] | None
    std: tuple[float, float, float]
    utc: datetime | None = None


@dataclass
class FixGate:
    """The checks of a position fix that no single sentence can fail: a jump further than the
    vessel can move since the last accepted fix (max_speed_mps times the time between them plus
    5 std), and a receiver repeating its last fix (frozen_after in a row). Counted in counts."""

    checks: Checks
    counts: dict[str, int]
    _last: tuple[float, float, float] | None = None  # t, north, east of the last accepted fix
    _same: int = 0

    def passes(self, t: float, north: float, east: float, std: float) -> bool:
        if self._last is not None:
            t0, n0, e0 = self._last
            reach = self.checks.max_speed_mps * max(t - t0, 0.0) + 5.0 * std
            if math.hypot(north - n0, east - e0) > reach:
                self.counts["jump"] += 1
                return False
            self._same = self._same + 1 if (north, east) == (n0, e0) else 0
            # repeats are proof of a frozen receiver only when its stated noise is well above
            # the sentence's resolution (a still, nearly noise-free fix repeats by rounding)
            if self._same >= self.checks.frozen_after - 1 and std > 3.0 * RESOLUTION_M:
                self.counts["frozen"] += 1
                return False
        self._last = (t, north, east)
        return True


@dataclass
class NmeaInput:
    datum: Datum
    checks: Checks = field(default_factory=Checks)
    heading_std_rad: float = math.radians(0.1)
    # about when the sentences are sent (UTC): the date of a cycle before the receiver's first
    # RMC or ZDA is the one that puts it nearest to it (None: such a cycle has no UTC)
    reference: Callable[[], datetime] | None = None
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(COUNTS, 0))
    _fix: tuple[float, float, float] | None = None  # north, east, std of the cycle
    _cycle_t: float | None = None
    _pending: bool = False  # a GNSS cycle waiting for its heading
    _t0: float | None = None
    _time: time | None = None  # the GNSS cycle's time of day
    _date: date | None = None  # the receiver's date, from RMC or ZDA
    _gate: FixGate | None = None

    def __post_init__(self) -> None:
        self._gate = FixGate(self.checks, self.counts)

    def feed(self, text: str) -> list[Sample]:
        """One sentence; the samples it completes: a fix's once its heading (HDT) follows the
        GNSS cycle, a cycle without a fix at once (it needs no heading), and a cycle whose
        heading never came when the next one begins (a sample without a fix)."""
        line = text.strip()
        if not (line.startswith(("$", "!")) and len(line) > 3 and line[-3] == "*"):
            self.counts["malformed"] += 1  # not a sentence: no talker, no checksum field
            return []
        try:
            msg = pynmea2.parse(line, check=True)
        except pynmea2.ChecksumError:
            self.counts["checksum"] += 1
            return []
        except (pynmea2.ParseError, ValueError, AttributeError, TypeError):
            self.counts["malformed"] += 1
            return []
        kind = getattr(msg, "sentence_type", "")
        if kind == "GGA":
            return self._gga(msg)
        if kind == "GST" and self._fix is not None:
            std = _number(getattr(msg, "std_dev_latitude", None))
            if std is not None and std >= 0.0:  # 0: a noise-free sensor says so
                self._fix = (self._fix[0], self._fix[1], std)
        elif kind == "HDT":
            return self._heading(msg)
        elif kind in ("RMC", "ZDA"):
            self._take_date(msg)
        return []

    def _take_date(self, msg: pynmea2.NMEASentence) -> None:
        try:
            if msg.sentence_type == "RMC":
                self._date = msg.datestamp if isinstance(msg.datestamp, date) else self._date
            else:
                self._date = date(int(msg.year), int(msg.month), int(msg.day))
        except (TypeError, ValueError, AttributeError):
            self.counts["malformed"] += 1

    def _utc(self) -> datetime | None:
        if self._time is None:
            return None
        clock = self._time.replace(tzinfo=None)
        if self._date is not None:
            return datetime.combine(self._date, clock, UTC)
        if self.reference is None:
            return None
        near = self.reference()
        days = (near.date() + timedelta(days=d) for d in (-1, 0, 1))
        return min((datetime.combine(d, clock, UTC) for d in days), key=lambda t: abs(t - near))

    def _gga(self, msg: pynmea2.NMEASentence) -> list[Sample]:
        previous = self._flush_without_heading()
        t = _seconds(msg.timestamp)
        if t is None:
            self.counts["malformed"] += 1
            return previous
        if self._t0 is None:
            self._t0 = t
        earlier = _seconds(self._time)
        if self._date is not None and earlier is not None and t < earlier - 43200.0:
            self._date += timedelta(days=1)  # past midnight before this cycle's date came
        self._time = msg.timestamp
        self._cycle_t = (t - self._t0) % 86400.0  # across midnight
        self._pending = True
        quality = int(msg.gps_qual or 0)
        lat, lon = msg.latitude if msg.lat else None, msg.longitude if msg.lon else None
        if quality == 0 or lat is None or lon is None:
            self.counts["no_fix"] += 1
            self._fix = None
            self._pending = False  # a cycle without a fix: its sample is complete now
            return [*previous, Sample(self._cycle_t, None, self._std(1.0), self._utc())]
        north, east = self.datum.local(lat, lon)
        hdop = _number(msg.horizontal_dil)
        std = hdop * UERE_M.get(quality, UERE_M[1]) if hdop else self.checks.default_std_m
        self._fix = (north, east, std)  # checked once the cycle is complete (GST's std known)
        return previous

    def _checked(self, north: float, east: float, std: float) -> tuple[float, float, float] | None:
        """The fix, or None when it jumped or froze (counted)."""
        assert self._cycle_t is not None and self._gate is not None
        return (north, east, std) if self._gate.passes(self._cycle_t, north, east, std) else None

    def _heading(self, msg: pynmea2.NMEASentence) -> list[Sample]:
        if not self._pending or self._cycle_t is None:
            return []  # a heading without its GNSS cycle: the next cycle brings one
        self._pending = False
        heading = _number(getattr(msg, "heading", None))
        if heading is None or not math.isfinite(heading):
            self.counts["bad_heading"] += 1
            return [Sample(self._cycle_t, None, self._std(1.0), self._utc())]
        fix = None if self._fix is None else self._checked(*self._fix)
        if fix is None:
            return [Sample(self._cycle_t, None, self._std(1.0), self._utc())]
        north, east, std = fix
        self.counts["accepted"] += 1
        psi = math.remainder(math.radians(heading), 2.0 * math.pi)
        return [Sample(self._cycle_t, (north, east, psi), self._std(std), self._utc())]

    def _flush_without_heading(self) -> list[Sample]:
        """A GNSS cycle with a fix that got no heading before the next one: a sample without a
        fix, counted."""
        if not self._pending or self._cycle_t is None:
            return []
        self._pending = False
        self.counts["bad_heading"] += 1
        return [Sample(self._cycle_t, None, self._std(1.0), self._utc())]

    def _std(self, position: float) -> tuple[float, float, float]:
        return (position, position, self.heading_std_rad)


def _number(text: object) -> float | None:
    try:
        value = float(str(text))
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _seconds(t: object) -> float | None:
    """Seconds of the day of a sentence's time (a datetime.time), None when it has none."""
    if not isinstance(t, time):
        return None
    return t.hour * 3600.0 + t.minute * 60.0 + t.second + t.microsecond * 1e-6


def read_log(
    lines: Iterable[str], datum: Datum, checks: Checks = Checks()
) -> tuple[list[Sample], dict[str, int]]:
    """Every sample of a sentence log (one sentence a line, as `nc -ul` or the bag's
    nmea/sentences give it), and what was refused."""
    reader = NmeaInput(datum, checks)
    samples = [s for line in lines if line.strip() for s in reader.feed(line)]
    return samples, dict(reader.counts)
