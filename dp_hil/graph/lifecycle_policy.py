"""What a graph's manager wants of each node's lifecycle, and what to do when a node is elsewhere
(ROS-free: the launcher and `lifecycle_manager` act on it, the tests check it without rclpy).

The manager (`dp-hil run`, `lifecycle_manager`) says which state it wants every node in
(`want`) before it asks for a transition; a transition it did not ask for (a stranger's `ros2
lifecycle set`, any process's ChangeState request) shows up on the node's transition_event topic
(`seen`). After a short grace (the manager's own request may still be on its way, the plant may
be reporting that it finished) a node that is still not where the manager wants it is due to be
brought back (`due`): the transitions from its state to the wanted one (`path`), or, once
finalized, a restart of its process.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from enum import StrEnum


class State(StrEnum):
    """The primary states of a ROS 2 managed node (lifecycle_msgs/msg/State labels)."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    FINALIZED = "finalized"


# the transitions a primary state has (by the label the launcher uses), and where each leads
TRANSITIONS_FROM: dict[State, dict[str, State]] = {
    State.UNCONFIGURED: {"configure": State.INACTIVE, "shutdown": State.FINALIZED},
    State.INACTIVE: {
        "activate": State.ACTIVE,
        "cleanup": State.UNCONFIGURED,
        "shutdown": State.FINALIZED,
    },
    State.ACTIVE: {"deactivate": State.INACTIVE, "shutdown": State.FINALIZED},
    State.FINALIZED: {},
}
GRACE_S = 0.2  # a node away from the wanted state this long is brought back (the plant's
# report that it finished, which comes before its own deactivation, has arrived by then)


class OnDeparture(StrEnum):
    """What the manager does when a node leaves the state it wants without being asked."""

    RESTORE = "restore"  # bring it back (ERROR, then OK when it is back)
    REPORT = "report"  # ERROR only: e.g. to let an operator pause the plant by hand


def allowed(state: State, transition: str) -> bool:
    """Does `state` have `transition`? (The manager never asks for one it has not.)"""
    return transition in TRANSITIONS_FROM[state]


def path(state: State, goal: State) -> list[str] | None:
    """The transitions from state to goal (shortest, never through shutdown); [] when there;
    None when goal cannot be reached (finalized: only a new process can)."""
    if state == goal:
        return []
    steps: list[tuple[State, list[str]]] = [(state, [])]
    seen = {state}
    while steps:
        here, done = steps.pop(0)
        for transition, there in TRANSITIONS_FROM[here].items():
            if transition == "shutdown" or there in seen:
                continue
            if there == goal:
                return [*done, transition]
            seen.add(there)
            steps.append((there, [*done, transition]))
    return None


@dataclass(frozen=True)
class Departure:
    """A node seen leaving the state the manager wants, and who may have asked."""

    node: str
    state: State
    at: float  # monotonic time it was seen
    requesters: tuple[str, ...] = ()

    def describe(self, wanted: State) -> str:
        who = (
            "requested by " + ", ".join(self.requesters)
            if self.requesters
            else "who asked is not known (no other client of its change_state service was seen)"
        )
        return (
            f"{self.node} went {self.state} without the manager asking (it wants {wanted}); {who}"
        )


@dataclass
class LifecycleWatch:
    """The manager's wanted state per node and the departures from it not yet remedied."""

    names: Iterable[str]
    grace_s: float = GRACE_S
    wanted: dict[str, State] = field(init=False)
    departures: dict[str, Departure] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        self.wanted = dict.fromkeys(self.names, State.UNCONFIGURED)

    def want(self, node: str, state: State) -> None:
        """The manager is about to bring node to state (or accepts it there: a finished plant)."""
        self.wanted[node] = state
        departure = self.departures.get(node)
        if departure is not None and departure.state == state:
            del self.departures[node]

    def seen(self, node: str, state: State, now: float, requesters: Iterable[str] = ()) -> None:
        """node reached state (its transition_event). Not the wanted one: a departure."""
        if node not in self.wanted:
            return
        if state == self.wanted[node]:
            self.departures.pop(node, None)
            return
        if node not in self.departures:
            self.departures[node] = Departure(node, state, now, tuple(sorted(set(requesters))))

    def due(self, now: float) -> list[Departure]:
        """Departures older than the grace and still standing: to be remedied now."""
        return [
            d
            for d in self.departures.values()
            if now - d.at >= self.grace_s and d.state != self.wanted[d.node]
        ]

    def remedied(self, node: str) -> None:
        self.departures.pop(node, None)
