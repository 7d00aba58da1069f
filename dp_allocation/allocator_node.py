"""Allocator node: control/wrench -> thrust/command (JointState effort per thruster [N]; with a
layout's allocation also position = each thruster's angle [rad]), and thrust/allocated (the
wrench those commands give: what the thrusters were told). With command_udp HOST:PORT the
commands leave as a DP computer that speaks no ROS sends them, the UDP command datagram
(dp_common/command_datagram.py, seq counting from 0), and the node has no thrust/command
endpoint.

The paper's allocation (clip, scale, qp: B^-1 and limits) needs only the wrench. A layout's
(pinv, constrained) starts each sample from where the thrusters are: the plant's thrust/feedback
of the same sample (what each working thruster delivers, at its angle; a failed one is left
out), so wrench k waits for feedback k (or takes the latest before it when that one was lost)."""

from __future__ import annotations

import socket
from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from dp_allocation.allocation import AllocationConfig, allocate
from dp_allocation.layout import LayoutConfig, ThrusterState, allocate_layout
from dp_allocation.params import ALLOCATOR, AllocatorSettings
from dp_common.command_datagram import MAX_SEQ, encode
from dp_common.params import period_ns
from dp_hil.ros.conversions import (
    feedback_from_joint_state,
    joint_state_msg,
    stamp_ns,
    tau_from_wrench,
    wrench_msg,
)
from dp_hil.ros.diagnostics import OK, WARN
from dp_hil.ros.node import DpNode
from dp_hil.ros.process import run_node
from dp_hil.ros.topics import CONTROL_WRENCH, THRUST_ALLOCATED, THRUST_COMMAND, THRUST_FEEDBACK

KEEP = 50  # feedback samples kept to join with their wrench (a second at 50 Hz)


class AllocatorNode(DpNode[AllocatorSettings]):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("allocator", ALLOCATOR, **kwargs)
        self.cleanup()

    def configure(self) -> None:
        target = self.settings.command_udp
        # a DP computer that speaks no ROS: the command datagram, and no thrust/command endpoint
        # at all (the plant takes that topic from the UDP bridge alone)
        self._pub = None if target else self.publisher(THRUST_COMMAND)
        self._udp: socket.socket | None = None
        if target:
            self._udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._seq = 0
        # only for an observer fed what was sent (observer_thrust 'allocated'; it checks its side)
        self._allocated_pub = (
            self.publisher(THRUST_ALLOCATED) if self.settings.publish_allocated else None
        )
        self.subscription(CONTROL_WRENCH, self._on_wrench)
        self.expect_input(CONTROL_WRENCH)
        if self.settings.thrust_feedback:
            self.subscription(THRUST_FEEDBACK, self._on_feedback)
            self.expect_input(THRUST_FEEDBACK)

    def cleanup(self) -> None:
        udp: socket.socket | None = getattr(self, "_udp", None)
        if udp is not None:
            udp.close()
            self._udp = None
        self._allocated = 0
        self._saturated = 0
        self._bad = 0
        self._feedback: dict[int, ThrusterState] = {}
        self._waiting: dict[int, np.ndarray] = {}  # wrenches waiting for their feedback

    def _on_feedback(self, msg: JointState) -> None:
        self.mark_input(THRUST_FEEDBACK)
        cfg = self.settings.config
        try:
            thrust, angle, available = feedback_from_joint_state(msg, cfg.thruster_names)
        except ValueError as exc:
            self._bad += 1
            self.log.warning(f"ignored thrust feedback: {exc}")
            return
        stamp = stamp_ns(msg)
        previous = self._latest_before(stamp)
        if previous is not None:  # a failed thruster's angle: where it was last seen
            angle = np.where(available, angle, previous.angle)
        else:
            angle = np.where(available, angle, [t.line for t in cfg.thrusters])
        self._feedback[stamp] = ThrusterState(thrust, angle, available)
        while len(self._feedback) > KEEP:  # the oldest first (they arrive in stamp order)
            del self._feedback[next(iter(self._feedback))]
        for waiting in sorted(s for s in self._waiting if s <= stamp):
            self._command(waiting, self._waiting.pop(waiting))

    def _latest_before(self, stamp: int) -> ThrusterState | None:
        earlier = [s for s in self._feedback if s <= stamp]
        return self._feedback[max(earlier)] if earlier else None

    def _on_wrench(self, msg: WrenchStamped) -> None:
        self.mark_input(CONTROL_WRENCH)
        if not self.active:
            return
        try:
            tau = tau_from_wrench(msg)
        except ValueError as exc:
            self._bad += 1
            self.log.warning(f"ignored wrench: {exc}")
            return
        stamp = stamp_ns(msg)
        if self.settings.thrust_feedback and stamp not in self._feedback:
            if not self._feedback or max(self._feedback) < stamp:
                self._waiting[stamp] = tau  # its feedback is on its way
                return
        self._command(stamp, tau)

    def _command(self, stamp: int, tau: np.ndarray) -> None:
        cfg = self.settings.config
        try:
            if isinstance(cfg, LayoutConfig):
                now = self._feedback.get(stamp) or self._latest_before(stamp)
                if now is None:
                    raise ValueError(f"no thrust feedback at or before stamp {stamp}")
                out = allocate_layout(cfg, tau, now, period_ns(self.settings.rate_hz) * 1e-9)
                thrust, angle, achieved = out.thrust, out.angle, out.tau_achieved
                saturated = out.saturated
            else:
                assert isinstance(cfg, AllocationConfig)
                result = allocate(cfg, tau)
                thrust, angle, achieved = result.u, None, cfg.B @ result.u
                saturated = bool(result.saturated)
        except ValueError as exc:
            self._bad += 1
            self.log.warning(f"ignored wrench: {exc}")
            return
        self._allocated += 1
        self._saturated += int(saturated)
        self._send(cfg.thruster_names, thrust, stamp, angle)
        if self._allocated_pub is not None:
            self._allocated_pub.publish(wrench_msg(achieved, stamp))

    def _send(
        self, names: Sequence[str], thrust: np.ndarray, stamp: int, angle: np.ndarray | None
    ) -> None:
        if self._pub is not None:
            self._pub.publish(joint_state_msg(names, thrust, stamp, angle))
            return
        assert self._udp is not None and self.settings.command_udp is not None
        angles = None if angle is None else angle.tolist()
        datagram = encode(self._seq % (MAX_SEQ + 1), names, thrust.tolist(), angles)
        self._seq += 1
        try:
            self._udp.sendto(datagram.encode("ascii"), self.settings.command_udp)
        except OSError as exc:  # the vessel unreachable: that command lost, the watchdog's
            self.log.warning(f"command datagram not sent: {exc}")

    def health(self) -> tuple[int, str, dict[str, Any]]:
        fraction = self._saturated / self._allocated if self._allocated else 0.0
        values: dict[str, Any] = {
            "method": self.settings.config.method,
            "allocated": self._allocated,
            "saturated": self._saturated,
            "saturated_fraction": f"{fraction:.3f}",
            "bad_wrenches": self._bad,  # and feedback
        }
        if self._bad:
            return WARN, f"{self._bad} invalid wrenches or feedback ignored", values
        return (WARN, "saturated", values) if fraction > 0.5 else (OK, "ok", values)


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(AllocatorNode, args))


if __name__ == "__main__":
    main()
