"""What a graph run does about a node's exit and a full disk, decided without any process."""

from __future__ import annotations

import pytest

from dp_hil.graph.policies import (
    EXIT_BAD_PARAMETER,
    MAX_RESPAWNS,
    Exit,
    OnDiskFull,
    OnNodeExit,
    on_bag_closed,
    on_exit,
)


@pytest.mark.parametrize(
    ("policy", "expected"),
    [(OnNodeExit.RESPAWN, Exit.RESPAWN), (OnNodeExit.CONTINUE, Exit.CONTINUE),
     (OnNodeExit.ABORT, Exit.ABORT)],
)  # fmt: skip
def test_a_control_side_node_that_dies_during_the_run_follows_the_policy(
    policy: OnNodeExit, expected: Exit
) -> None:
    for node in ("observer", "controller", "allocator"):
        assert on_exit(policy, node, -9, respawns=0, running=True) == expected


@pytest.mark.parametrize(
    ("node", "code", "respawns", "running"),
    [
        ("plant", -9, 0, True),  # the vessel's state: never respawned
        ("recorder", -9, 0, True),  # the bag: never respawned
        ("controller", -9, 0, False),  # during bring-up
        ("controller", EXIT_BAD_PARAMETER, 0, True),  # it refused its parameters
        ("controller", -9, MAX_RESPAWNS, True),  # the respawns are used up
        ("somebody", -9, 0, True),  # not a role of the graph
    ],
)
def test_these_exits_always_abort_the_run(
    node: str, code: int, respawns: int, running: bool
) -> None:
    assert on_exit(OnNodeExit.RESPAWN, node, code, respawns, running) == Exit.ABORT


def test_a_bag_closed_early_stops_the_run_or_lets_it_go_on_unrecorded() -> None:
    assert on_bag_closed(OnDiskFull.STOP) == Exit.ABORT
    assert on_bag_closed(OnDiskFull.CONTINUE) == Exit.CONTINUE
