"""The allocator node (dp_allocation.allocator_node) in this process over real DDS."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import (
    WrenchStamped,
)
from sensor_msgs.msg import JointState

from dp_allocation.allocation import AllocationConfig, allocate
from dp_allocation.allocator_node import AllocatorNode
from dp_hil.ros.conversions import (
    stamp_ns,
    tau_from_wrench,
    wrench_msg,
)
from test.node.rig import Probe, start_parameters
from test.ros_helpers import bring_up, spin_until


def test_allocator_publishes_named_thruster_forces_with_the_same_stamp(ros) -> None:
    ctx, executor = ros
    node = AllocatorNode(
        context=ctx,
        namespace="/t_alloc",
        parameter_overrides=start_parameters(
            thrusters__max_thrust_N=[4.0, 4.0, 2.0], publish_allocated=True
        ),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_alloc")
    wrench = probe.pub(WrenchStamped, "control/wrench")
    out = probe.listen(JointState, "thrust/command")
    sent = probe.listen(WrenchStamped, "thrust/allocated")
    bring_up(executor, node)
    probe.wait_matched(executor, wrench)
    wrench.publish(wrench_msg([20.0, -3.0, 1.0], 7))
    assert spin_until(executor, lambda: len(out) >= 1 and len(sent) >= 1)
    assert stamp_ns(out[0]) == 7 == stamp_ns(sent[0])
    assert list(out[0].name) == ["stern_port", "stern_starboard", "bow"]
    cfg = AllocationConfig(node.settings.config.thrusters)
    expected = allocate(cfg, [20.0, -3.0, 1.0]).u
    np.testing.assert_allclose(out[0].effort, expected)
    assert max(abs(np.asarray(out[0].effort)) - [4.0, 4.0, 2.0]) <= 1e-12
    np.testing.assert_allclose(tau_from_wrench(sent[0]), cfg.B @ expected)  # B u, not the ask
