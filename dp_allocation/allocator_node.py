"""Allocator node: control/wrench -> thrust/command (JointState effort per thruster [N]),
and thrust/allocated (the wrench B u those efforts give: what the thrusters were told)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped

from dp_allocation.allocation import AllocationConfig, allocate
from dp_allocation.layout import LayoutConfig
from dp_allocation.params import ALLOCATOR, AllocatorSettings
from dp_hil.ros.conversions import joint_state_msg, stamp_ns, tau_from_wrench, wrench_msg
from dp_hil.ros.diagnostics import OK, WARN
from dp_hil.ros.node import DpNode
from dp_hil.ros.process import run_node
from dp_hil.ros.topics import CONTROL_WRENCH, THRUST_ALLOCATED, THRUST_COMMAND


class AllocatorNode(DpNode[AllocatorSettings]):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("allocator", ALLOCATOR, **kwargs)
        self.cleanup()

    def configure(self) -> None:
        if isinstance(self.settings.config, LayoutConfig):
            raise ValueError(
                f"allocation method {self.settings.config.method!r} needs the thrusters' "
                "feedback, which the graph does not carry yet: run it in process "
                "(dp-hil simulate)"
            )
        self._pub = self.publisher(THRUST_COMMAND)
        # only for an observer fed what was sent (observer_thrust 'allocated'; it checks its side)
        self._allocated_pub = (
            self.publisher(THRUST_ALLOCATED) if self.settings.publish_allocated else None
        )
        self.subscription(CONTROL_WRENCH, self._on_wrench)
        self.expect_input(CONTROL_WRENCH)

    def cleanup(self) -> None:
        self._allocated = 0
        self._saturated = 0
        self._bad = 0

    def _on_wrench(self, msg: WrenchStamped) -> None:
        self.mark_input(CONTROL_WRENCH)
        if not self.active:
            return
        cfg = self.settings.config
        assert isinstance(cfg, AllocationConfig)  # configure refused a layout
        try:
            result = allocate(cfg, tau_from_wrench(msg))
        except ValueError as exc:
            self._bad += 1
            self.log.warning(f"ignored wrench: {exc}")
            return
        self._allocated += 1
        self._saturated += int(result.saturated)
        stamp = stamp_ns(msg)
        self._pub.publish(joint_state_msg(cfg.thruster_names, result.u, stamp))
        if self._allocated_pub is not None:
            self._allocated_pub.publish(wrench_msg(cfg.B @ result.u, stamp))

    def health(self) -> tuple[int, str, dict[str, Any]]:
        fraction = self._saturated / self._allocated if self._allocated else 0.0
        values: dict[str, Any] = {
            "method": self.settings.config.method,
            "allocated": self._allocated,
            "saturated": self._saturated,
            "saturated_fraction": f"{fraction:.3f}",
            "bad_wrenches": self._bad,
        }
        if self._bad:
            return WARN, f"{self._bad} invalid wrenches ignored", values
        return (WARN, "saturated", values) if fraction > 0.5 else (OK, "ok", values)


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(AllocatorNode, args))


if __name__ == "__main__":
    main()
