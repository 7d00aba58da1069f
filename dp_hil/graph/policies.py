"""What a graph run does when something happens, as pure decisions (ROS-free, no processes: the
unit tests ask them directly; dp_hil.graph.graph_run acts on them)."""

from __future__ import annotations

from enum import StrEnum

from dp_common.params import EXIT_BAD_PARAMETER
from dp_hil.ros.roster import BY_ROLE

MAX_RESPAWNS = 3


class OnNodeExit(StrEnum):
    """The run's policy for a control-side node that exits during the run."""

    ABORT = "abort"
    CONTINUE = "continue"  # without it: the plant's watchdog holds the safe state
    RESPAWN = "respawn"


class OnDiskFull(StrEnum):
    """The run's policy when the recorder closes the bag early (the disk under it is full)."""

    STOP = "stop"
    CONTINUE = "continue"  # unrecorded: the metrics from the live samples


class SensorQos(StrEnum):
    """The sensor path's QoS (sensors/pose, sensors/twist)."""

    RELIABLE = "reliable"
    BEST_EFFORT = "best_effort"  # volatile: a lost sample is not repeated


class SensorInput(StrEnum):
    """What the control side reads the vessel's sensors from: the plant's own topic, or the
    vessel's equipment as a real vessel has it, through the sensor input node (NMEA 0183 over
    UDP from the NMEA output, or the ROS drivers' NavSatFix + Imu)."""

    NATIVE = "native"
    NMEA = "nmea"
    NAVSAT = "navsat"


class Split(StrEnum):
    NETNS = "netns"  # the vessel and the control side in two network namespaces


class Exit(StrEnum):
    """What to do about one node's exit."""

    RESPAWN = "respawn"
    CONTINUE = "continue"
    ABORT = "abort"


def on_exit(policy: OnNodeExit, node: str, code: int, respawns: int, running: bool) -> Exit:
    """A node process exited with `code` after `respawns` respawns: during bring-up (not
    running), the plant or the recorder (not respawnable), a refused parameter, or once the
    respawns are used up, the run aborts; else the policy decides."""
    role = BY_ROLE.get(node)
    if (
        not running
        or policy == OnNodeExit.ABORT
        or role is None
        or not role.respawnable
        or code == EXIT_BAD_PARAMETER
        or respawns >= MAX_RESPAWNS
    ):
        return Exit.ABORT
    return Exit.RESPAWN if policy == OnNodeExit.RESPAWN else Exit.CONTINUE


def on_bag_closed(policy: OnDiskFull) -> Exit:
    """The recorder closed the bag early: stop the run, or go on unrecorded."""
    return Exit.ABORT if policy == OnDiskFull.STOP else Exit.CONTINUE
