"""The stamp window against the wall clock and the steady wall clock (dp_hil.ros.freshness):
a step of the wall clock either way cannot wedge a node, a stale backlog is still stale."""

from __future__ import annotations

import pytest

from dp_hil.ros.freshness import Freshness, SteadyWall, Verdict

S = 1_000_000_000  # ns per second
T0 = 1_800_000_000 * S  # a wall-clock time [ns]


def _node(newest: int | None = T0) -> Freshness:
    return Freshness(window_ns=2 * S, newest_ns=newest)


def test_without_a_step_the_rule_is_the_plain_window() -> None:
    node = _node()
    assert node.judge(T0 + S // 20, T0, T0)[0] is Verdict.FRESH
    verdict, why = node.judge(T0 - 10 * S, T0, T0)
    assert verdict is Verdict.STALE and "stamped 10.000 s before" in why
    verdict, why = node.judge(T0 + 10**6 * S, T0, T0)
    assert verdict is Verdict.FUTURE and "in the future" in why


def test_a_stopped_process_still_rejects_its_backlog() -> None:
    """SIGSTOP for 5 s: the queued samples are 5 s old and no clock stepped."""
    node = _node(newest=T0)
    now = T0 + 5 * S
    assert node.judge(T0 + S // 20, now, now)[0] is Verdict.STALE


@pytest.mark.parametrize("step_s", [10, -10])
def test_after_a_step_samples_on_either_clock_are_fresh(step_s: int) -> None:
    """The machine's clock stepped: the plant's old-timeline samples agree with the steady
    clock, its re-anchored ones with the stepped wall clock."""
    node = _node()
    wall, steady = T0 + step_s * S, T0
    assert node.judge(T0 + S // 20, wall, steady)[0] is Verdict.FRESH  # before the re-anchor
    verdict, _ = node.judge(wall + S // 20, wall, steady)  # re-anchored
    assert verdict is (Verdict.FRESH if step_s > 0 else Verdict.NEW_TIMELINE)


def test_a_step_back_starts_a_new_timeline_once_then_the_new_one_is_plain() -> None:
    node = _node()
    wall = T0 - 10 * S
    verdict, why = node.judge(wall, wall, T0)
    assert verdict is Verdict.NEW_TIMELINE and "went back 10.000 s" in why
    node.taken(wall, verdict)
    assert node.newest_ns == wall  # restarted from it
    assert node.judge(wall + S // 20, wall + S // 20, T0)[0] is Verdict.FRESH


def test_an_injected_stale_sample_is_not_mistaken_for_a_new_timeline() -> None:
    """10 s old, while the clock did not step: it agrees with neither clock."""
    node = _node(newest=T0)
    assert node.judge(T0 - 10 * S, T0, T0)[0] is Verdict.STALE


def test_window_zero_checks_nothing_and_taken_keeps_the_newest() -> None:
    assert Freshness(0).judge(0, T0, T0)[0] is Verdict.FRESH
    node = _node(newest=None)
    node.taken(T0, Verdict.FRESH)
    node.taken(T0 - S, Verdict.FRESH)
    assert node.newest_ns == T0


def test_the_steady_wall_clock_ignores_steps_of_the_wall_clock() -> None:
    steady = SteadyWall(wall_anchor_ns=T0, monotonic_anchor_ns=5 * S)
    assert steady.now(7 * S) == T0 + 2 * S
    assert steady.offset_ns(T0 + 12 * S, 7 * S) == 10 * S  # the wall clock stepped +10 s
