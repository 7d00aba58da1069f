"""The topic table: the graph's shape as data, read by the nodes, the launcher, the recorder and
the analysis (instead of the same names and counts written in each).

Each row: topic (relative to the vessel namespace, or absolute), message type, the node that
publishes it, the nodes that read it (each possibly under a condition), its QoS, the condition
under which it exists, and how many messages a run of N samples carries (N + per_run).
A condition is (node, parameter, value): true when that node's parameter has that value; a node
evaluates only conditions on its own parameters (the plant cannot know the observer's input).
ROS-free: message types are names; `message_class` imports one.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from dp_common.choices import Mode
from dp_hil.ros.roster import CONTROL_SIDE, LOOP

Condition = tuple[str, str, Any]  # (node, parameter, value)

POSE = "state/pose"  # the control side's estimate eta_hat (observer node)
TWIST = "state/twist"  # nu_hat
SENSOR_POSE = "sensors/pose"
SENSOR_TWIST = "sensors/twist"
TRUTH_POSE = "truth/pose"
TRUTH_TWIST = "truth/twist"
TRUTH_ENVIRONMENT = "truth/environment"
TRUTH_ODOMETRY = "truth/odometry"
THRUST_APPLIED = "thrust/applied"
THRUST_COMMAND = "thrust/command"
THRUST_ALLOCATED = "thrust/allocated"
THRUST_FEEDBACK = "thrust/feedback"  # what each working thruster delivers, at its angle
CONTROL_WRENCH = "control/wrench"
DISTURBANCE_ESTIMATE = "disturbance/estimate"
DISTURBANCE_TRUTH = "disturbance/truth"
SETPOINT = "setpoint"
CONTROL_SETPOINT = "control/setpoint"  # the setpoint the controller acts on, from which sample
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"
# not in the table: the optional NMEA output's record of every sentence it sent
# (dp_plant/nmea_node.py), recorded when that node runs
NMEA_SENTENCES = "nmea/sentences"
# not in the table either: the vessel's sensors as a real vessel's drivers publish them (the NMEA
# node with navsat)
GNSS_FIX = "gnss/fix"  # sensor_msgs/NavSatFix
IMU = "imu/data"  # sensor_msgs/Imu: the heading (orientation) and yaw rate
INPUT_POSE = "input/pose"  # as sensors/pose, from the sensor input node


@dataclass(frozen=True)
class Reader:
    node: str
    when: Condition | None = None
    optional: bool = False  # a node a run may have or not (never waited for)


@dataclass(frozen=True)
class Topic:
    name: str
    type: str
    publisher: str  # a node, "operator" (setpoint) or "every node"
    readers: tuple[Reader, ...]
    qos: str  # a key of dp_hil.ros.qos.PROFILES
    per_run: int | None  # messages in a run of N samples: N + per_run; None: not per sample
    when: Condition | None = None
    control_side_may_read: bool = True  # False: ground truth, for the recorder and analysis only

    @property
    def chain(self) -> bool:
        """A topic of the sample chain: one message per sample, stamped with its k."""
        return self.per_run is not None


_WRENCH = "geometry_msgs/msg/WrenchStamped"
_THRUST_FROM = ("observer", "thrust_source")
_SENSORS_FROM = ("observer", "sensor_source")
TOPICS: tuple[Topic, ...] = (
    Topic(
        SENSOR_POSE,
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        "plant",
        (Reader("observer", (*_SENSORS_FROM, "plant")),),
        "chain",
        1,
    ),
    Topic(  # the vessel's sensors as they came from its equipment (dp_observer/input_node.py)
        INPUT_POSE,
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        "sensor_input",
        (Reader("observer", (*_SENSORS_FROM, "sensor_input")),),
        "chain",
        1,
        when=(*_SENSORS_FROM, "sensor_input"),
    ),
    Topic(
        SENSOR_TWIST,
        "geometry_msgs/msg/TwistWithCovarianceStamped",
        "plant",
        (Reader("observer", ("observer", "sensors.velocity", True)),),
        "chain",
        1,
        when=("plant", "sensors.velocity", True),
    ),
    Topic(
        POSE,
        "geometry_msgs/msg/PoseStamped",
        "observer",
        (Reader("controller"),),
        "chain",
        1,
    ),
    Topic(
        TWIST,
        "geometry_msgs/msg/TwistStamped",
        "observer",
        (Reader("controller"),),
        "chain",
        1,
    ),
    Topic(
        TRUTH_POSE,
        "geometry_msgs/msg/PoseStamped",
        "plant",
        (),
        "chain",
        1,
        control_side_may_read=False,
    ),
    Topic(
        TRUTH_TWIST,
        "geometry_msgs/msg/TwistStamped",
        "plant",
        (),
        "chain",
        1,
        control_side_may_read=False,
    ),
    Topic(
        TRUTH_ODOMETRY,
        "nav_msgs/msg/Odometry",
        "plant",
        (),
        "chain",
        1,
        control_side_may_read=False,
    ),
    Topic(
        TRUTH_ENVIRONMENT,
        "sensor_msgs/msg/JointState",
        "plant",
        (),
        "chain",
        0,
        control_side_may_read=False,
    ),
    Topic(
        THRUST_APPLIED,
        _WRENCH,
        "plant",
        (Reader("observer", (*_THRUST_FROM, "applied")),),
        "chain",
        0,
    ),
    Topic(DISTURBANCE_TRUTH, _WRENCH, "plant", (), "chain", 0, control_side_may_read=False),
    Topic(
        DISTURBANCE_ESTIMATE,
        _WRENCH,
        "observer",
        (Reader("controller"), Reader("consequence", optional=True)),
        "chain",
        1,
    ),
    Topic(
        CONTROL_WRENCH,
        _WRENCH,
        "controller",
        (Reader("allocator"), Reader("observer", (*_THRUST_FROM, "commanded"))),
        "chain",
        1,
    ),
    Topic(
        THRUST_COMMAND,
        "sensor_msgs/msg/JointState",
        "allocator",
        (Reader("plant"),),
        "chain",
        1,
    ),
    Topic(  # sample k: the thrusters as they are at t_k (the end of period k-1)
        THRUST_FEEDBACK,
        "sensor_msgs/msg/JointState",
        "plant",
        (
            Reader("allocator", ("allocator", "thrust_feedback", True)),
            Reader("consequence", optional=True),
        ),
        "chain",
        1,
        when=("plant", "thrust_feedback", True),
    ),
    Topic(
        THRUST_ALLOCATED,
        _WRENCH,
        "allocator",
        (Reader("observer", (*_THRUST_FROM, "allocated")),),
        "chain",
        1,
        when=("allocator", "publish_allocated", True),
    ),
    Topic(
        SETPOINT,
        "geometry_msgs/msg/PoseStamped",
        "operator",
        (Reader("controller"),),
        "setpoint",
        None,
    ),
    Topic(  # every setpoint taken, whoever sent it (a volatile `ros2 topic pub` included)
        CONTROL_SETPOINT,
        "geometry_msgs/msg/PoseStamped",
        "controller",
        (),
        "setpoint",
        None,
    ),
    Topic(
        CLOCK,
        "rosgraph_msgs/msg/Clock",
        "plant",
        (),
        "clock",
        None,
        when=("plant", "mode", Mode.LOCKSTEP),
    ),
    Topic(
        DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", "every node", (), "diagnostics", None
    ),
)
BY_NAME = {t.name: t for t in TOPICS}
# the nodes that publish chain topics: the plant, the control side (roster) and the sensor input
NODES = (*LOOP, "sensor_input")
TRUTH_TOPICS = tuple(t.name for t in TOPICS if not t.control_side_may_read)


def _check_truth_readers() -> None:
    """No control-side node may be a reader of ground truth (the table is checked on import)."""
    for t in TOPICS:
        if not t.control_side_may_read and any(r.node in CONTROL_SIDE for r in t.readers):
            raise AssertionError(f"topic table: the control side reads ground truth {t.name}")


_check_truth_readers()
CHAIN_TOPICS = tuple(t.name for t in TOPICS if t.chain)
# what the vessel's sensors send the control computer: its QoS may be set per run (reliable, the
# table's, or best effort: a lost sample is not repeated)
SENSOR_PATH = (SENSOR_POSE, SENSOR_TWIST)
# the plant's true pose in its /diagnostics values (the launcher's progress line without a
# live reader of truth/pose)
PLANT_POSE_KEYS = ("north_m", "east_m", "yaw_rad")


def holds(condition: Condition | None, params: Mapping[str, Mapping[str, Any]]) -> bool | None:
    """True/False if the condition can be evaluated on params (node -> values), else None."""
    if condition is None:
        return True
    node, name, value = condition
    if node not in params or name not in params[node]:
        return None
    return bool(params[node][name] == value)


def existing(params: Mapping[str, Mapping[str, Any]]) -> tuple[Topic, ...]:
    """The topics a graph with these parameters has (an unknowable condition counts as true)."""
    return tuple(t for t in TOPICS if holds(t.when, params) is not False)


def readers(topic: Topic, params: Mapping[str, Mapping[str, Any]]) -> tuple[str, ...]:
    """The nodes certain to read topic under params (unknowable conditions: not counted)."""
    return tuple(r.node for r in topic.readers if not r.optional and holds(r.when, params))


def publications(node: str, own: Mapping[str, Any]) -> list[tuple[Topic, int]]:
    """(topic, readers it must be matched with) of every topic the node publishes."""
    params = {node: own}
    return [(t, len(readers(t, params))) for t in existing(params) if t.publisher == node]


def subscriptions(node: str, own: Mapping[str, Any]) -> list[Topic]:
    """The topics the node reads, given its own parameters."""
    params = {node: own}
    return [t for t in existing(params) if node in readers(t, params)]


def thrust_source_topic(source: str) -> str:
    """The topic an observer with thrust_source `source` reads its thrust from."""
    for t in TOPICS:
        for r in t.readers:
            if r.node == "observer" and r.when == (*_THRUST_FROM, source):
                return t.name
    raise ValueError(f"no topic carries the observer's thrust source {source!r}")


def expected_counts(steps: int, params: Mapping[str, Mapping[str, Any]]) -> dict[str, int]:
    """Messages per chain topic in a run of `steps` samples: states 0..N, and the control side
    answers every state (also N, which the plant no longer integrates)."""
    return {t.name: steps + t.per_run for t in existing(params) if t.per_run is not None}


def absolute(name: str, namespace: str) -> str:
    return name if name.startswith("/") else f"{namespace.rstrip('/')}/{name}"


def message_class(type_name: str) -> type:
    """`geometry_msgs/msg/PoseStamped` -> the rclpy message class."""
    package, kind, name = type_name.split("/")
    cls: type = getattr(importlib.import_module(f"{package}.{kind}"), name)
    return cls
