"""What any process on the domain may ask of a running node, and what the node answers: lifecycle
requests valid or not (from anyone, or only from the graph's manager), run-time parameters
within the physics, ROS's built-in parameters, the clock-step rehearsal (issue 22)."""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from dp_control.controller_node import ControllerNode
from dp_hil.ros.node import DpNode
from dp_hil.ros.qos import CHAIN_QOS
from dp_plant.plant_node import PlantNode
from test.ros_helpers import bring_up, spin_until


def _ask(executor: SingleThreadedExecutor, asker: Node, node: DpNode[Any], t: int) -> bool:
    """A ChangeState request from `asker`, as `ros2 service call` sends it; its answer."""
    client = asker.create_client(ChangeState, f"{node.get_fully_qualified_name()}/change_state")
    assert spin_until(executor, client.service_is_ready)
    request = ChangeState.Request()
    request.transition.id = t
    future = client.call_async(request)
    assert spin_until(executor, future.done)
    asker.destroy_client(client)
    return bool(future.result().success)


def _set(executor: SingleThreadedExecutor, asker: Node, target: str, **values: Any) -> Any:
    client = AsyncParameterClient(asker, target)
    assert client.wait_for_services(timeout_sec=10.0)
    params = [Parameter(k.replace("__", "."), value=v) for k, v in values.items()]
    future = client.set_parameters(params)
    assert spin_until(executor, future.done)
    return future.result().results[0]


def _peers(ctx: Any, executor: SingleThreadedExecutor, ns: str) -> Node:
    """The controller's peers: its three inputs' publisher and its output's reader."""
    peer = Node("peer", namespace=ns, context=ctx)
    for msg_type, topic in (
        (PoseStamped, "state/pose"),
        (TwistStamped, "state/twist"),
        (WrenchStamped, "disturbance/estimate"),
    ):
        peer.create_publisher(msg_type, topic, CHAIN_QOS)
    peer.create_subscription(WrenchStamped, "control/wrench", lambda msg: None, CHAIN_QOS)
    executor.add_node(peer)
    return peer


def test_an_invalid_lifecycle_request_is_refused_and_the_node_lives_on(ros: Any) -> None:
    """Issue 22, case 1: `configure` sent to an active node ended the process (rclpy raised
    RCLError into the executor); now the answer is success: false and the node stays active."""
    ctx, executor = ros
    overrides = [Parameter("stranger_action", value="report")]  # the peer is no observer node
    node = ControllerNode(context=ctx, namespace="/g_req", parameter_overrides=overrides)
    executor.add_node(node)
    _peers(ctx, executor, "/g_req")
    asker = Node("asker", namespace="/elsewhere", context=ctx)
    executor.add_node(asker)
    assert not _ask(executor, asker, node, Transition.TRANSITION_ACTIVATE)  # unconfigured
    bring_up(executor, node)
    assert not _ask(executor, asker, node, Transition.TRANSITION_CONFIGURE)
    assert not _ask(executor, asker, node, Transition.TRANSITION_CLEANUP)
    assert node.lifecycle_state() == "active" and node.lifecycle_refusals == 3
    level, message, values = node.status()
    assert values["lifecycle_refusals"] == 3
    assert _ask(executor, asker, node, Transition.TRANSITION_DEACTIVATE)  # a valid one is done
    level, message, _ = node.status()
    assert node.lifecycle_state() == "inactive"
    assert level == b"\x01" and message.startswith("not active (inactive)")  # says so, WARN
    node.destroy_node()


def test_with_lifecycle_from_manager_only_the_managers_requests_are_taken(ros: Any) -> None:
    ctx, executor = ros
    overrides = [Parameter("lifecycle_from", value="manager")]
    node = ControllerNode(context=ctx, namespace="/g_mgr", parameter_overrides=overrides)
    executor.add_node(node)
    manager = Node("lifecycle_manager", namespace="/g_mgr", context=ctx)
    stranger = Node("intruder", namespace="/g_mgr", context=ctx)
    for n in (manager, stranger):
        executor.add_node(n)
    assert not _ask(executor, stranger, node, Transition.TRANSITION_CONFIGURE)
    assert node.lifecycle_state() == "unconfigured"
    # the stranger's client is gone from the graph once destroyed: the manager alone is heard
    assert spin_until(executor, lambda: not node.lifecycle_clients(exclude_managers=True))
    assert _ask(executor, manager, node, Transition.TRANSITION_CONFIGURE)
    assert node.lifecycle_state() == "inactive"
    node.destroy_node()


def test_run_time_parameters_are_validated_like_a_scenarios(ros: Any) -> None:
    """Issue 22, cases 4, 5, 6, 9: a gain the sample rate cannot carry, use_sim_time on an
    active node, an absurd disturbance, an unknown fault name: each refused with its reason."""
    ctx, executor = ros
    plant = PlantNode(
        context=ctx,
        namespace="/g_par",
        parameter_overrides=[Parameter("mode", value="lockstep"), Parameter("rate_hz", value=20.0)],
    )
    controller = ControllerNode(
        context=ctx, namespace="/g_par", parameter_overrides=[Parameter("rate_hz", value=20.0)]
    )
    asker = Node("asker", namespace="/g_par", context=ctx)
    for n in (plant, controller, asker):
        executor.add_node(n)
    refused = _set(executor, asker, "/g_par/controller", gains__K1=[1e4, 1e4, 1e4])
    assert not refused.successful and "the sampled closed loop at 20 Hz" in refused.reason
    assert "unstable" in refused.reason
    refused = _set(executor, asker, "/g_par/plant", disturbance__d=[1e300, 1.0, 0.1])
    assert not refused.successful and "not a sea" in refused.reason
    refused = _set(executor, asker, "/g_par/plant", inject_sensor_fault="bogus")
    assert not refused.successful and "must be one of" in refused.reason
    assert _set(executor, asker, "/g_par/plant", inject_sensor_fault="nan").successful
    assert _set(executor, asker, "/g_par/controller", use_sim_time=True).successful  # inactive
    assert _set(executor, asker, "/g_par/controller", use_sim_time=False).successful
    controller.trigger_configure()
    controller.active = True  # as after activation (its peers are not there to match)
    refused = _set(executor, asker, "/g_par/controller", use_sim_time=True)
    assert not refused.successful and "while the node is active" in refused.reason
    for n in (plant, controller):
        n.destroy_node()


def test_a_clock_offset_steps_the_nodes_wall_clock_and_nothing_else(ros: Any) -> None:
    ctx, executor = ros
    node = ControllerNode(context=ctx, namespace="/g_clk")
    asker = Node("asker", namespace="/g_clk", context=ctx)
    for n in (node, asker):
        executor.add_node(n)
    before = node.now_ns()
    assert _set(executor, asker, "/g_clk/controller", clock_offset_s=10.0).successful
    after = node.now_ns()
    assert before is not None and after is not None and 9.9e9 < after - before < 11e9
    clocks = node.clocks_ns()
    assert clocks is not None and 9.9e9 < clocks[0] - clocks[1] < 10.1e9  # the steady one stays
    refused = _set(executor, asker, "/g_clk/controller", clock_offset_s=1e9)
    assert not refused.successful and "+-86400" in refused.reason
    node.destroy_node()
