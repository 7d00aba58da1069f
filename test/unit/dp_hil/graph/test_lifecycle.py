"""ManagedGraph's answer to a lost lifecycle response (rmw drops one when the client's reader is
not matched yet: "failed to send response (timeout)"): the node's state decides whether the
transition happened, else the request is sent again. Clients here are stand-ins for the two
services only; the graph tests run the real ones."""

from __future__ import annotations

from typing import Any

import pytest
from lifecycle_msgs.msg import State
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.task import Future

from dp_hil.graph import lifecycle
from dp_hil.graph.lifecycle import LifecycleError, ManagedGraph


class Service:
    """Answers call_async with the next of `answers` (None: the answer is lost)."""

    def __init__(self, answers: list[Any]) -> None:
        self.answers = answers
        self.requests = 0
        self.dropped: list[Future] = []

    def call_async(self, request: Any) -> Future:
        self.requests += 1
        future = Future()
        answer = self.answers.pop(0) if self.answers else None
        if answer is not None:
            future.set_result(answer)
        return future

    def remove_pending_request(self, future: Future) -> None:
        self.dropped.append(future)


def _graph(change: Service, get: Service) -> ManagedGraph:
    graph = ManagedGraph.__new__(ManagedGraph)
    graph._spin = lambda: None  # type: ignore[method-assign]
    graph._change = {"observer": change}
    graph._get = {"observer": get}
    graph.names = ("observer",)
    graph.on_request = lambda name, state: None
    return graph


def _state(state_id: int) -> GetState.Response:
    response = GetState.Response()
    response.current_state.id = state_id
    return response


@pytest.fixture(autouse=True)
def quick(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(lifecycle, "ANSWER_S", 0.01)


def test_a_lost_answer_to_a_transition_that_happened_is_success() -> None:
    change = Service([None])  # the node configured, its answer lost
    get = Service([_state(State.PRIMARY_STATE_UNCONFIGURED), _state(State.PRIMARY_STATE_INACTIVE)])
    assert _graph(change, get).transition("observer", "configure", deadline=1e12)
    assert change.requests == 1 and len(change.dropped) == 1 and get.requests == 2


def test_a_lost_request_is_sent_again() -> None:
    change = Service([None, ChangeState.Response(success=True)])
    unconfigured = _state(State.PRIMARY_STATE_UNCONFIGURED)
    get = Service([unconfigured, unconfigured])  # before; after the lost one: it did not happen
    assert _graph(change, get).transition("observer", "configure", deadline=1e12)
    assert change.requests == 2


def test_no_answer_at_all_fails_at_the_deadline_naming_the_node() -> None:
    import time

    change, get = Service([]), Service([])
    with pytest.raises(LifecycleError, match="observer"):
        _graph(change, get).transition("observer", "activate", deadline=time.monotonic() + 0.2)


def test_a_transition_the_state_has_not_is_never_sent() -> None:
    """Deactivating a node that deactivated itself (the finished plant) is done already; one
    the state has not (activate an unconfigured node) is refused here, not sent."""
    change = Service([])
    get = Service([_state(State.PRIMARY_STATE_INACTIVE), _state(State.PRIMARY_STATE_UNCONFIGURED)])
    graph = _graph(change, get)
    wanted: list[Any] = []
    graph.on_request = lambda name, state: wanted.append((name, state))
    assert graph.transition("observer", "deactivate", deadline=1e12)  # inactive already
    assert not graph.transition("observer", "activate", deadline=1e12)  # unconfigured
    assert change.requests == 0 and get.requests == 2
    assert [str(s) for _, s in wanted] == ["inactive"]  # told what it wants where it is
