"""Named choices that several subsystems share (a StrEnum each: equal to its string, so a
parameter file or a YAML scenario carries the plain value). A subsystem's own choices live with
its contract (dp_plant.params: TimeoutAction, SensorFault; dp_observer.params: ThrustSource)."""

from __future__ import annotations

from enum import StrEnum


class Mode(StrEnum):
    """How the plant keeps time: it owns /clock and waits for every command (lockstep), or it
    steps on the wall clock and holds the last command (realtime, HIL)."""

    LOCKSTEP = "lockstep"
    REALTIME = "realtime"


class StrangerAction(StrEnum):
    """A publisher on a chain input other than the node the topic table names: ignore that
    input while it is there (safe: the plant's watchdog applies its safe action) or only
    report it."""

    SAFE = "safe"
    REPORT = "report"


class Executor(StrEnum):
    """The rclpy executor a node process spins (the first is the default)."""

    EVENTS = "events"
    SINGLE = "single"


class LifecycleFrom(StrEnum):
    """Who may request a node's lifecycle transitions: any client of its services, or only the
    graph's manager (while it is their only client; dp_hil.ros.node)."""

    ANY = "any"
    MANAGER = "manager"


def values(choices: type[StrEnum]) -> tuple[str, ...]:
    """The plain strings of a choice (for parameter specs and argparse)."""
    return tuple(str(c.value) for c in choices)
