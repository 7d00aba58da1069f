"""Samples too far apart to integrate across: with the period known, or learnt from them."""

from __future__ import annotations

from dp_common.gaps import GapDetector

MS = 1_000_000


def test_with_a_known_period_a_gap_is_more_than_max_gap_periods() -> None:
    gaps = GapDetector(max_gap_periods=10, period_ns=50 * MS)
    assert not gaps.is_gap(None, 0)  # the first sample
    assert not gaps.is_gap(0, 500 * MS)  # exactly 10 periods
    assert gaps.is_gap(0, 501 * MS)
    assert gaps.periods(500 * MS) == 10.0


def test_a_learnt_period_is_the_shortest_step_and_nothing_is_a_gap_before() -> None:
    gaps = GapDetector(max_gap_periods=10)
    assert not gaps.is_gap(0, 10**12)  # no period yet
    gaps.learn(100 * MS)
    gaps.learn(50 * MS)
    gaps.learn(0)  # a repeated stamp teaches nothing
    assert gaps.period_ns == 50 * MS
    assert gaps.is_gap(0, 501 * MS) and not gaps.is_gap(0, 500 * MS)
