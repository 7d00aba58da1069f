"""UDP command bridge (vessel side): a DP computer that does not speak ROS commands the thrusters
with the datagram of dp_common/command_datagram.py (`$PDPHT,seq,name,thrust,angle,...*hh`);
each valid one goes on at once as thrust/command (JointState), stamped with the plant's sample
in progress (the latest sensors/pose), so the plant's own checks (names, finite values, the
stamp window), its timing and its watchdog apply as to the allocator's commands: `ros2 run
dp_hil commands_udp --ros-args -r __ns:=/cs2` with the plant's command_source commands_udp
(`dp-hil run --commands-udp`, which also sends the allocator's commands this way).

One source, as the plant's rule for thrust/command: the first sender (address and port) of a
valid command is the DP computer; a valid command from any other is refused, counted and an
ERROR on /diagnostics naming it, and with stranger_action safe (default) no command at all goes
on until the stranger has been silent for restart_s (the plant's watchdog takes the thrusters
to its safe action). A datagram that does not decode (framing, checksum, thrusters, numbers),
from anyone, is refused and counted as invalid (noise on the port, e.g. a stray DDS packet,
commands nothing and makes no one the DP computer); one that is stale (its seq not above the
last one taken; after a silence of restart_s a new count starts) is refused and counted; the
last reason is on /diagnostics. Nothing refused ever reaches the plant.

lockstep (the plant steps on each command): each sample takes exactly one command, in order. A
command that comes before its sample has reached the bridge (the DP computer can be quicker
than the bridge's own subscription) is held and goes on with that sample, not with the one
already answered; a newer command replaces a held one (counted superseded), and one held
longer than restart_s is dropped (stale).

Not a managed node: it works from its start. Parameters: host (127.0.0.1), port (10111),
thrusters.names (the vessel's), restart_s (1.0), stranger_action (safe | report), lockstep
(false).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dp_common.command_datagram import Command, decode
from dp_common.thrusters import CS2_THRUSTERS
from dp_hil.ros.conversions import joint_state_msg, stamp_ns
from dp_hil.ros.diagnostics import ERROR, OK, WARN, diagnostics_msg
from dp_hil.ros.process import run_unmanaged
from dp_hil.ros.qos import CHAIN_QOS, DIAGNOSTICS_QOS, volatile
from dp_hil.ros.topics import DIAGNOSTICS, SENSOR_POSE, THRUST_COMMAND
from dp_hil.ros.udp import Address, UdpReceiver

COMMAND_PORT = 10111
STATUS = "commands_udp"
COUNTS = (
    "forwarded", "invalid", "stale", "stranger", "before_first_sample", "while_stranger", "held",
    "superseded",
)  # fmt: skip


class CommandUdpNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("commands_udp", **kwargs)
        defaults: dict[str, Any] = {
            "host": "127.0.0.1",
            "port": COMMAND_PORT,
            "thrusters.names": [t.name for t in CS2_THRUSTERS],
            "restart_s": 1.0,
            "stranger_action": "safe",
            "lockstep": False,
        }
        p = {k: self.declare_parameter(k, v).value for k, v in defaults.items()}
        self.log: RcutilsLogger = self.get_logger()  # type: ignore[no-untyped-call]
        self.names = [str(n) for n in p["thrusters.names"]]
        self.restart_s = float(p["restart_s"])
        if not self.restart_s > 0.0:
            raise ValueError(f"restart_s must be > 0, got {self.restart_s}")
        if p["stranger_action"] not in ("safe", "report"):
            raise ValueError(f"stranger_action must be safe or report, got {p['stranger_action']}")
        self.safe = p["stranger_action"] == "safe"
        self.lockstep = bool(p["lockstep"])
        self.counts = dict.fromkeys(COUNTS, 0)
        self.last_error = ""
        self.sender: Address | None = None  # the DP computer: the first sender
        self.stranger: tuple[Address, float] | None = None  # the last other sender, when
        self.seq: tuple[int, float] | None = None  # the last seq taken, when
        self.sample_stamp: int | None = None
        self.answered: int | None = None  # the sample stamp of the last command forwarded
        self.held: tuple[Command, float] | None = None  # lockstep: a command before its sample
        self._pub = self.create_publisher(JointState, THRUST_COMMAND, CHAIN_QOS)
        self._diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._sub = self.create_subscription(
            PoseWithCovarianceStamped, SENSOR_POSE, self._on_sample, volatile(10, reliable=True)
        )
        self._udp = UdpReceiver(str(p["host"]), int(p["port"]), self._on_datagram)
        self._timer = self.create_timer(1.0, self._report)
        self.log.info(f"thruster commands in: {self._udp.address} ({', '.join(self.names)})")

    def _on_sample(self, msg: PoseWithCovarianceStamped) -> None:
        with self._udp.lock:  # (the datagrams come on the receiving thread)
            self.sample_stamp = stamp_ns(msg)
            if self.held is not None:
                command, received = self.held
                self.held = None
                if time.time() - received < self.restart_s:
                    self._forward(command, self.sample_stamp)
                else:
                    self.counts["stale"] += 1
                    self.last_error = f"seq {command.seq} held beyond restart_s for its sample"

    def _on_datagram(self, received: float, data: bytes, sender: Address) -> None:
        try:
            command = decode(data.decode("ascii", errors="replace"), self.names)
        except ValueError as exc:
            self.counts["invalid"] += 1
            self.last_error = f"from {sender[0]}:{sender[1]}: {exc}"
            return
        if self.sender is None:
            self.sender = sender
            self.log.info(f"DP computer: {sender[0]}:{sender[1]}")
        elif sender != self.sender:
            self.counts["stranger"] += 1
            if self.stranger is None or self.stranger[0] != sender:
                self.log.error(
                    f"stranger {sender[0]}:{sender[1]} sends thruster commands; only "
                    f"{self.sender[0]}:{self.sender[1]} may"
                    + ("; no command goes on while it does" if self.safe else "; reported only")
                )
            self.stranger = (sender, received)
            return
        if self.safe and self.stranger is not None:
            if received - self.stranger[1] < self.restart_s:
                self.counts["while_stranger"] += 1
                return
            self.log.info("the stranger is silent: commands go on again")
            self.stranger = None
        self._take(received, command)

    def _take(self, received: float, command: Command) -> None:
        if self.seq is not None:
            seq, at = self.seq
            if command.seq <= seq and received - at < self.restart_s:
                self.counts["stale"] += 1
                self.last_error = f"stale seq {command.seq} (last taken {seq})"
                return
        if self.lockstep and (self.sample_stamp is None or self.sample_stamp == self.answered):
            if self.held is not None:
                self.counts["superseded"] += 1
            self.held = (command, received)  # its sample is on its way: it goes on with it
            self.counts["held"] += 1
            self.seq = (command.seq, received)
            return
        if self.sample_stamp is None:
            self.counts["before_first_sample"] += 1  # the plant has not started: nothing to
            return  # command yet
        self.seq = (command.seq, received)
        self._forward(command, self.sample_stamp)

    def _forward(self, command: Command, stamp: int) -> None:
        self._pub.publish(joint_state_msg(self.names, command.thrust, stamp, command.angles))
        self.answered = stamp
        self.counts["forwarded"] += 1

    def _report(self) -> None:
        with self._udp.lock:
            values: dict[str, Any] = {**self.counts, "last_error": self.last_error}
        if self.sender is not None:
            values["sender"] = f"{self.sender[0]}:{self.sender[1]}"
        if self.stranger is not None:
            level, text = ERROR, f"stranger {self.stranger[0][0]}:{self.stranger[0][1]}"
        elif self.last_error:
            level, text = WARN, f"refused: {self.last_error}"
        else:
            level, text = OK, "commands fine"
        self._diag.publish(diagnostics_msg(self, level, STATUS, text, values))

    def close(self) -> None:
        self._report()
        self._udp.close()


def main(args: Sequence[str] | None = None) -> int:
    return run_unmanaged("commands_udp", CommandUdpNode, args, in_loop=True)


if __name__ == "__main__":
    sys.exit(main())
