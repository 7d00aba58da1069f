"""What the graph's manager does about lifecycle states (dp_hil.graph.lifecycle_policy), without
ROS: which transitions a state has, the way back to active, departures and their grace."""

from __future__ import annotations

import pytest

from dp_hil.graph.lifecycle_policy import GRACE_S, LifecycleWatch, State, allowed, path


@pytest.mark.parametrize(
    ("state", "transition", "ok"),
    [
        (State.ACTIVE, "deactivate", True),
        (State.ACTIVE, "configure", False),  # issue 22 case 1: rclpy raised, the node died
        (State.INACTIVE, "deactivate", False),  # case 2: the finished plant deactivated itself
        (State.UNCONFIGURED, "activate", False),
        (State.FINALIZED, "cleanup", False),
    ],
)
def test_a_state_has_only_its_own_transitions(state: State, transition: str, ok: bool) -> None:
    assert allowed(state, transition) is ok


def test_the_way_back_to_active_from_every_state() -> None:
    assert path(State.ACTIVE, State.ACTIVE) == []
    assert path(State.INACTIVE, State.ACTIVE) == ["activate"]
    assert path(State.UNCONFIGURED, State.ACTIVE) == ["configure", "activate"]
    assert path(State.FINALIZED, State.ACTIVE) is None  # only a new process
    assert path(State.ACTIVE, State.UNCONFIGURED) == ["deactivate", "cleanup"]


def _watch() -> LifecycleWatch:
    watch = LifecycleWatch(["controller", "plant"])
    for name in watch.wanted:
        watch.want(name, State.ACTIVE)
    return watch


def test_a_transition_nobody_asked_for_is_due_after_the_grace_naming_who_may_have() -> None:
    watch = _watch()
    watch.seen("controller", State.INACTIVE, 10.0, ["/_ros2cli_8428"])
    assert watch.due(10.0 + GRACE_S / 2) == []
    (due,) = watch.due(10.0 + 1.01 * GRACE_S)
    assert due.node == "controller" and due.state == State.INACTIVE
    text = due.describe(watch.wanted["controller"])
    assert "controller went inactive without the manager asking" in text
    assert "requested by /_ros2cli_8428" in text


def test_what_the_manager_asked_for_is_no_departure() -> None:
    watch = _watch()
    watch.want("controller", State.INACTIVE)  # the end of the run
    watch.seen("controller", State.INACTIVE, 10.0)
    assert watch.due(99.0) == []


def test_a_departure_is_over_when_the_node_is_back_or_the_manager_accepts_it() -> None:
    watch = _watch()
    watch.seen("controller", State.INACTIVE, 10.0)
    watch.seen("controller", State.ACTIVE, 10.1)  # someone activated it again
    assert watch.due(99.0) == []
    watch.seen("plant", State.INACTIVE, 20.0)
    watch.want("plant", State.INACTIVE)  # it finished: deactivating itself is its job
    assert watch.due(99.0) == []


def test_without_another_client_in_the_graph_who_asked_is_said_to_be_unknown() -> None:
    watch = _watch()
    watch.seen("plant", State.UNCONFIGURED, 0.0, [])
    (due,) = watch.due(1.0)
    assert "who asked is not known" in due.describe(State.ACTIVE)


def test_unknown_nodes_are_not_watched() -> None:
    watch = _watch()
    watch.seen("stranger", State.INACTIVE, 0.0)
    assert watch.due(99.0) == [] and "stranger" not in watch.wanted
