"""What the node tests build around a node under test: a probe that publishes into and
listens to one namespace, parameter lists, an observer with its inputs and outputs."""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import (
    PoseStamped,
    PoseWithCovarianceStamped,
    TwistStamped,
    TwistWithCovarianceStamped,
    WrenchStamped,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from dp_hil.ros.qos import CHAIN_QOS
from dp_observer.observer_node import ObserverNode
from test.ros_helpers import bring_up, spin_until


class Probe:
    """A test node that publishes into and listens to one namespace."""

    def __init__(self, ctx: Any, executor: SingleThreadedExecutor, ns: str) -> None:
        self.node = Node("probe", namespace=ns, context=ctx)
        self.executor = executor
        executor.add_node(self.node)
        self.received: dict[str, list[Any]] = {}

    def pub(self, msg_type: type, topic: str) -> Any:
        return self.node.create_publisher(msg_type, topic, CHAIN_QOS)

    def listen(self, msg_type: type, topic: str) -> list[Any]:
        box: list[Any] = []
        self.node.create_subscription(msg_type, topic, box.append, CHAIN_QOS)
        return box

    def commander(self, name: str = "allocator") -> Any:
        """A thrust/command publisher on a node of its own: the plant accepts commands only
        from this namespace's allocator node."""
        node = Node(name, namespace=self.node.get_namespace(), context=self.node.context)
        self.executor.add_node(node)
        return node.create_publisher(JointState, "thrust/command", CHAIN_QOS)

    def wait_matched(self, executor: SingleThreadedExecutor, *pubs: Any) -> None:
        assert spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in pubs))


def parameters(**values: Any) -> list[Parameter]:
    return [Parameter(name.replace("__", "."), value=v) for name, v in values.items()]


def start_parameters(**values: Any) -> list[Parameter]:
    """A node's start parameters; the stamp window off unless given: these tests stamp from 0
    on a wall clock."""
    return parameters(**{"input_stamp_window_s": 0.0, "stranger_action": "report", **values})


class ObserverRig:
    """An observer node brought up with a probe publishing its inputs (sensors/pose,
    sensors/twist, thrust/applied) and listening to its three outputs."""

    def __init__(self, ctx: Any, executor: SingleThreadedExecutor, ns: str) -> None:
        self.node = ObserverNode(context=ctx, namespace=ns, parameter_overrides=start_parameters())
        executor.add_node(self.node)
        probe = Probe(ctx, executor, ns)
        self.pose = probe.pub(PoseWithCovarianceStamped, "sensors/pose")
        self.twist = probe.pub(TwistWithCovarianceStamped, "sensors/twist")
        self.applied = probe.pub(WrenchStamped, "thrust/applied")
        self.estimates = probe.listen(WrenchStamped, "disturbance/estimate")
        self.poses = probe.listen(PoseStamped, "state/pose")
        self.twists = probe.listen(TwistStamped, "state/twist")
        bring_up(executor, self.node)
        probe.wait_matched(executor, self.pose, self.twist, self.applied)
