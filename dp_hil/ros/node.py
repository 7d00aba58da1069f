"""What every dp_hil node shares: parameters, 1 Hz diagnostics, input staleness, clean shutdown.

Shutdown: rclpy's own signal handlers end busy nodes with tracebacks, so nodes install their
own SIGINT/SIGTERM handlers that set a flag, and spin a SingleThreadedExecutor with spin_once
(the multi-threaded one lost messages on this 2-core machine).
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any, Generic, TypeVar

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from dp_common.params import NodeContract
from dp_hil.ros.param_bridge import ParameterBridge
from dp_hil.ros.qos import CHAIN_QOS, DIAGNOSTICS_QOS
from dp_hil.ros.topics import DIAGNOSTICS

T = TypeVar("T")

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
# An input older than this [s, wall] is reported stale once the node has received it.
STALE_AFTER_S = 1.0
EXIT_BAD_PARAMETER = 2
RT_PRIORITY_ENV = "DP_HIL_RT_PRIORITY"


class DpNode(Node, Generic[T]):
    """Base of the four nodes. Subclasses implement `health()` for their diagnostics.

    Chain endpoints are created with chain_publisher / chain_subscription, which also record
    how many peers each must be matched with. `connected` is True once every one is matched
    pairwise (not only visible in the graph); diagnostics report it at once when it turns
    True, and the plant starts stepping only when every node of its vessel reports it.
    """

    def __init__(self, name: str, contract: NodeContract[T], **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.params = ParameterBridge(self, contract, self.on_settings)
        self._inputs: dict[str, float | None] = {}
        self._links: list[tuple[str, Callable[[], int], int]] = []
        self.connected = False
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self.publish_diagnostics, clock=self.steady)
        self._link_timer = self.create_timer(0.05, self._check_links, clock=self.steady)

    def chain_publisher(self, msg_type: type, topic: str, readers: int = 1) -> Publisher:
        pub = self.create_publisher(msg_type, topic, CHAIN_QOS)
        if readers > 0:
            self._links.append((f"{topic} (readers)", pub.get_subscription_count, readers))
        return pub

    def chain_subscription(
        self, msg_type: type, topic: str, callback: Callable[[Any], None], writers: int = 1
    ) -> Subscription:
        sub = self.create_subscription(msg_type, topic, callback, CHAIN_QOS)
        if writers > 0:
            self._links.append((f"{topic} (writers)", sub.get_publisher_count, writers))
        return sub

    def unmatched(self) -> list[str]:
        return [f"{name} {count()}/{need}" for name, count, need in self._links if count() < need]

    def _check_links(self) -> None:
        connected = not self.unmatched()
        if connected != self.connected:
            self.connected = connected
            self.publish_diagnostics()

    @property
    def settings(self) -> T:
        return self.params.settings

    def on_settings(self, settings: T) -> None:
        """Called after a run-time parameter change was validated and accepted."""

    def expect_input(self, *topics: str) -> None:
        for topic in topics:
            self._inputs.setdefault(topic, None)

    def mark_input(self, topic: str) -> None:
        self._inputs[topic] = time.monotonic()

    def health(self) -> tuple[int, str, dict[str, Any]]:
        """(level, message, key values) of the node's own function; staleness is added."""
        return OK, "ok", {}

    def publish_diagnostics(self) -> None:
        level, message, values = self.health()
        values["connected"] = self.connected
        if not self.connected:
            values["unmatched"] = "; ".join(self.unmatched())
        now = time.monotonic()
        problems = []
        for topic, seen in self._inputs.items():
            age = None if seen is None else now - seen
            values[f"age_s[{topic}]"] = "never" if age is None else f"{age:.3f}"
            if age is not None and age > STALE_AFTER_S:
                problems.append(f"stale {topic} ({age:.1f} s)")
        if problems and level == OK:
            level = WARN
        if problems:
            message = "; ".join([*problems, message])
        status = DiagnosticStatus(
            level=level,
            name=f"dp_hil/{self.get_name()}",
            message=message,
            hardware_id=self.get_namespace(),
            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    def on_shutdown(self) -> None:
        """Last words before the node is destroyed (e.g. a summary in the log)."""


def apply_rt_priority(log: Callable[[str], None]) -> None:
    """SCHED_FIFO at $DP_HIL_RT_PRIORITY (set by `dp-hil run --mode realtime`), if allowed.

    The nodes are event-driven (they sleep in spin_once), so a real-time class only shortens
    their wake-up latency; without the privilege the node runs normally and says so.
    """
    value = os.environ.get(RT_PRIORITY_ENV, "")
    if not value or value == "0":
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(value)))
        log(f"real-time scheduling: SCHED_FIFO priority {value}")
    except (OSError, ValueError) as exc:
        log(f"real-time scheduling not available ({exc}); running with normal priority")


def run_node(factory: Callable[[], DpNode[Any]], args: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node, spin until SIGINT/SIGTERM; exit code 2 on bad parameters."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"requested": False}

    def request_stop(signum: int, frame: FrameType | None) -> None:
        stop["requested"] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        node = factory()
    except (ValueError, TypeError, ParameterException) as exc:
        print(f"[dp_hil] invalid parameter: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETER
    # Objects built at start-up live for the whole run: keep the collector from walking them
    # again and again in the control loop (collections of a big heap cost milliseconds).
    gc.collect()
    gc.freeze()
    apply_rt_priority(node.get_logger().info)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop["requested"] and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.on_shutdown()  # also after an exception: the recorder must close its bag
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
