"""The launcher's own node: it publishes the setpoint, drives the lifecycle transitions, follows
the run on the nodes' /diagnostics and, when no bag keeps them, reads the chain topics raw."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from dp_hil.ros.conversions import eta_from_pose, pose_msg
from dp_hil.ros.diagnostics import ERROR, OK, diagnostics_msg
from dp_hil.ros.qos import CHAIN_READER_QOS, DIAGNOSTICS_QOS, SETPOINT_QOS
from dp_hil.ros.roster import LAUNCHER
from dp_hil.ros.topics import DIAGNOSTICS, SETPOINT, TRUTH_POSE, existing, message_class
from dp_hil.scenario.scenario import Scenario
from dp_plant.report import PlantReport


@dataclass
class NodeReport:
    """The last diagnostics key/values one node published."""

    values: dict[str, str] = field(default_factory=dict)
    received: int = 0


class RunMonitor(Node):
    """Setpoint publisher, lifecycle driver and, if live, raw reader of the chain topics."""

    def __init__(
        self,
        scn: Scenario,
        params: dict[str, dict[str, Any]],
        namespace: str,
        context: Context,
        live: bool = True,
    ) -> None:
        super().__init__(LAUNCHER, namespace=namespace, context=context)
        self.dt = scn.dt
        self.live = live
        self.chain = [t for t in existing(params) if t.chain] if live else []
        self.raw: dict[str, list[bytes]] = {t.name: [] for t in self.chain}
        # The chain's readers sit on a node no executor spins (made only when live): take()
        # empties their queues at once each turn of the launcher's loop, where an executor
        # would wake and dispatch once per message (16 per sample: lockstep without a recorder
        # ran slower than with).
        self._intake: Node | None = None
        self._subs: list[Any] = []
        if self.chain:
            self._intake = Node(
                f"{LAUNCHER}_intake",
                namespace=namespace,
                context=context,
                use_global_arguments=False,
            )
            self._subs = [
                self._intake.create_subscription(
                    message_class(t.type), t.name, _never_called, CHAIN_READER_QOS, raw=True
                )
                for t in self.chain
            ]
        self.reports: dict[str, NodeReport] = {}
        self.create_subscription(
            DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, DIAGNOSTICS_QOS
        )
        self._setpoint_pub = self.create_publisher(PoseStamped, SETPOINT, SETPOINT_QOS)
        self._setpoint = scn.eta_d
        self._events_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.events: list[dict[str, Any]] = []

    def take(self) -> int:
        """Move what the chain's reader queues hold into raw; returns how many messages."""
        taken = 0
        for t, sub in zip(self.chain, self._subs, strict=True):
            into = self.raw[t.name]
            with sub.handle:
                while (message := sub.handle.take_message(sub.msg_type, True)) is not None:
                    into.append(message[0])
                    taken += 1
        return taken

    def destroy_node(self) -> None:
        if self._intake is not None:
            self._intake.destroy_node()
        super().destroy_node()  # type: ignore[no-untyped-call]

    @property
    def plant(self) -> PlantReport:
        """The plant's last report."""
        return PlantReport.from_values(self.report("plant").values)

    def event(self, level: str, message: str, **values: Any) -> None:
        """A fault ("error") or a recovery ("ok"): kept for the metrics and published on
        /diagnostics as dp_hil/launcher, so the bag has it."""
        self.events.append(
            {
                "level": level,
                "message": message,
                "sample": self.samples(),  # not live: resolved from the bag after the run
                "wall_time_ns": time.time_ns(),
                **values,
            }
        )
        code = ERROR if level == "error" else OK
        self._events_pub.publish(diagnostics_msg(self, code, "dp_hil/launcher", message, values))

    def samples(self) -> int:
        """Samples the plant has published as far as the launcher knows (live: seen; else the
        plant's last report)."""
        if self.live:
            return len(self.raw.get(TRUTH_POSE, []))
        return self.plant.step + 1 if "step" in self.report("plant").values else 0

    def sim_time(self) -> float:
        """The plant's time [s] as far as the launcher has seen it."""
        return max(0, self.samples() - 1) * self.dt

    def report(self, node: str) -> NodeReport:
        return self.reports.setdefault(node, NodeReport())

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith("dp_hil/") and status.hardware_id == self.get_namespace():
                report = self.report(status.name.removeprefix("dp_hil/"))
                report.values = {kv.key: kv.value for kv in status.values}
                report.received += 1

    def publish_setpoint(self) -> None:
        self._setpoint_pub.publish(pose_msg(self._setpoint, 0))

    def unmatched(self) -> list[str]:
        """Chain topics the monitor's own subscriptions are not matched on yet."""
        return [
            self.resolve_topic_name(t.name)
            for t, sub in zip(self.chain, self._subs, strict=True)
            if sub.get_publisher_count() < 1
        ]

    def latest_pose(self) -> np.ndarray | None:
        """The vessel's latest true pose: the live sample, or the plant's last report."""
        samples = self.raw.get(TRUTH_POSE, [])
        if samples:
            return eta_from_pose(deserialize_message(samples[-1], PoseStamped))
        pose = self.plant.pose
        return None if pose is None else np.array(pose, dtype=float)


def _never_called(msg: Any) -> None:
    """The intake node is not spun: its subscriptions are read by RunMonitor.take."""
