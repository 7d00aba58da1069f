"""One diagnostics status of a node, as the /diagnostics message every dp_hil process
publishes (the nodes at 1 Hz, the launcher and lifecycle_manager for the graph)."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def diagnostics_msg(
    node: Any,
    level: Any,
    name: str,
    message: str,
    values: dict[str, Any],
    stamp_ns: int | None = None,
) -> DiagnosticArray:
    """One status of `node` (its namespace the hardware id), stamped stamp_ns (default: the
    node's clock)."""
    status = DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=node.get_namespace(),
        values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
    )
    msg = DiagnosticArray(status=[status])
    if stamp_ns is None:
        msg.header.stamp = node.get_clock().now().to_msg()
    else:
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return msg
