"""The plant node (dp_plant.plant_node) in this process over real DDS: lockstep stepping, the
realtime schedule and its catch-up, the thrust watchdog, strangers' commands."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import (
    PoseStamped,
    PoseWithCovarianceStamped,
    TwistWithCovarianceStamped,
    WrenchStamped,
)
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState

from dp_hil.ros.conversions import (
    eta_from_pose,
    eta_from_sensor_pose,
    joint_state_msg,
    nu_from_sensor_twist,
    stamp_ns,
    tau_from_wrench,
)
from dp_hil.ros.qos import CHAIN_QOS
from dp_hil.scenario.scenario import load_scenario
from dp_plant.environment import Weather
from dp_plant.plant import PlantConfig, initial_state, plant_step
from dp_plant.plant_node import PlantNode
from test.node.rig import Probe, parameters, start_parameters
from test.paths import SCENARIOS
from test.ros_helpers import bring_up, spin_until


def test_lockstep_plant_steps_only_when_the_command_for_its_stamp_arrives(ros) -> None:
    ctx, executor = ros
    eta0 = [5.0, 5.0, 0.17]
    node = PlantNode(
        context=ctx,
        namespace="/t_plant",
        parameter_overrides=start_parameters(
            mode="lockstep", initial__eta=eta0, disturbance__d=[1.0, 1.0, 0.1]
        ),
    )
    executor.add_node(node)
    assert node.lifecycle_state() == "unconfigured"
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    # no control side yet: activation is refused, naming what is unmatched
    assert node.trigger_activate() == TransitionCallbackReturn.FAILURE
    assert node.lifecycle_state() == "inactive"
    assert "sensors/pose (readers) 0/1" in "; ".join(node.unmatched())
    probe = Probe(ctx, executor, "/t_plant")
    poses = probe.listen(PoseWithCovarianceStamped, "sensors/pose")
    twists = probe.listen(TwistWithCovarianceStamped, "sensors/twist")
    truth = probe.listen(PoseStamped, "truth/pose")
    applied = probe.listen(WrenchStamped, "thrust/applied")
    command = probe.commander()
    assert spin_until(executor, lambda: node.trigger_activate() == TransitionCallbackReturn.SUCCESS)
    assert spin_until(executor, lambda: len(poses) >= 1)
    assert stamp_ns(poses[0]) == 0
    np.testing.assert_allclose(eta_from_sensor_pose(poses[0]), eta0, atol=1e-15)
    assert spin_until(executor, lambda: len(truth) >= 1)
    np.testing.assert_allclose(eta_from_pose(truth[0]), eta0, atol=1e-15)  # ideal sensors
    # a command for another stamp does not advance the plant
    names = ["stern_port", "stern_starboard", "bow"]
    command.publish(joint_state_msg(names, [9.0, 9.0, 9.0], 123))
    spin_until(executor, lambda: len(poses) >= 2, timeout_s=0.5)
    assert len(poses) == 1
    u = [2.0, -1.0, 0.5]
    command.publish(joint_state_msg(names, u, 0))
    assert spin_until(executor, lambda: len(poses) >= 2 and len(applied) >= 1)
    expected = plant_step(
        PlantConfig(environment=Weather(d=np.array([1.0, 1.0, 0.1]))),
        initial_state(PlantConfig(), eta0),
        u,
        0.0,
        0.01,
    )
    assert stamp_ns(poses[1]) == 10_000_000 and stamp_ns(applied[0]) == 0
    np.testing.assert_allclose(nu_from_sensor_twist(twists[1]), expected.state.nu, atol=1e-15)
    np.testing.assert_allclose(tau_from_wrench(applied[0]), expected.tau_applied)
    node.destroy_node()


def _realtime_plant(ctx: Any, executor: Any, namespace: str) -> tuple[Any, Any, list[Any], Any]:
    """A realtime plant at 20 Hz in namespace, a probe listening to thrust/applied and its
    command publisher."""
    node = PlantNode(
        context=ctx,
        namespace=namespace,
        parameter_overrides=start_parameters(mode="realtime", rate_hz=20.0),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, namespace)
    return node, probe, probe.listen(WrenchStamped, "thrust/applied"), probe.commander()


def test_with_command_timing_latest_a_period_applies_its_last_command_whatever_its_stamp(
    ros,
) -> None:
    """A DP computer on its own clock through the UDP bridge: every command is stamped with a
    stamp of its own and comes twice a period; the later one is what the period applies, and
    only the bridge may send them."""
    ctx, executor = ros
    node = PlantNode(
        context=ctx,
        namespace="/t_latest",
        parameter_overrides=start_parameters(
            mode="realtime", rate_hz=20.0, command_timing="latest", command_source="commands_udp"
        ),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_latest")
    applied = probe.listen(WrenchStamped, "thrust/applied")
    command = probe.commander("commands_udp")
    names = ["stern_port", "stern_starboard", "bow"]
    first, last = [1.0, 1.0, 0.5], [2.0, -1.0, 0.25]

    def answer(msg: PoseWithCovarianceStamped) -> None:
        command.publish(joint_state_msg(names, first, 777))  # not the sample's stamp
        command.publish(joint_state_msg(names, last, 778))

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    assert spin_until(executor, lambda: len(applied) >= 10, timeout_s=10.0)
    for msg in applied[1:]:
        np.testing.assert_allclose(tau_from_wrench(msg), PlantConfig().B @ np.array(last))
    _, _, values = node.health()
    assert values["deadline_misses"] == 0 and not node.unmatched()
    node.destroy_node()


def test_command_timing_latest_in_lockstep_is_refused_by_name(ros) -> None:
    ctx, _ = ros
    with pytest.raises(ValueError, match="command_timing latest needs mode realtime"):
        PlantNode(
            context=ctx,
            namespace="/t_latest_lockstep",
            parameter_overrides=start_parameters(mode="lockstep", command_timing="latest"),
        )


def test_realtime_plant_watchdog_zeroes_the_thrusters_without_commands_and_resumes(ros) -> None:
    """Commands stop for 10 periods: 2 periods held, from the 3rd zero thrust and ERROR on the
    diagnostics, then the first valid command resumes the loop."""
    ctx, executor = ros
    node, probe, applied, command = _realtime_plant(ctx, executor, "/t_watchdog")
    names, u = ["stern_port", "stern_starboard", "bow"], [1.0, 1.0, 0.5]
    first: list[int] = []
    gap = range(10, 20)

    def answer(msg: PoseWithCovarianceStamped) -> None:
        stamp = stamp_ns(msg)
        first.append(first[0] if first else stamp)
        k = (stamp - first[0]) // 50_000_000
        if k not in gap:
            command.publish(joint_state_msg(names, u, stamp))

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    health: list[tuple[Any, str]] = []

    def watch() -> bool:
        level, message, _ = node.health()
        health.append((level, message))
        return len(applied) >= 30

    assert spin_until(executor, watch, timeout_s=10.0)
    by_k = {(stamp_ns(m) - first[0]) // 50_000_000: tau_from_wrench(m) for m in applied}
    full = PlantConfig().B @ np.array(u)
    for k in (10, 11):  # within the timeout the last command is held
        np.testing.assert_allclose(by_k[k], full)
    for k in range(12, 20):  # then zero thrust
        np.testing.assert_array_equal(by_k[k], np.zeros(3))
    np.testing.assert_allclose(by_k[21], full)  # resumed
    errors = [m for level, m in health if level == DiagnosticStatus.ERROR]
    assert errors and "watchdog: no valid thrust command" in errors[0]
    assert health[-1][0] != DiagnosticStatus.ERROR  # recovered
    _, _, values = node.health()
    assert values["watchdog_events"] == 1 and values["watchdog_steps"] >= 8
    node.destroy_node()


def test_a_realtime_plant_whose_first_sample_is_never_answered_starts_without_it(ros) -> None:
    """The sample 0 lost (a best-effort sensor path): after FIRST_COMMAND_WAIT_S the schedule
    starts anyway, period 0 without a command (held zero), and later commands are applied."""
    from dp_plant.plant_node import FIRST_COMMAND_WAIT_S

    ctx, executor = ros
    node, probe, applied, command = _realtime_plant(ctx, executor, "/t_first")
    names, u = ["stern_port", "stern_starboard", "bow"], [1.0, 1.0, 0.5]
    first: list[int] = []

    def answer(msg: PoseWithCovarianceStamped) -> None:
        first.append(first[0] if first else stamp_ns(msg))
        if stamp_ns(msg) != first[0]:  # every sample but the first
            command.publish(joint_state_msg(names, u, stamp_ns(msg)))

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    started = time.monotonic()
    assert spin_until(executor, lambda: len(applied) >= 10, timeout_s=FIRST_COMMAND_WAIT_S + 5.0)
    assert time.monotonic() - started >= FIRST_COMMAND_WAIT_S - 0.5  # it waited first
    # by order, not by stamp: the schedule started 2 s late, so the stamps from sample 1 on were
    # re-anchored to the wall clock (the control side's stamp window would reject them)
    by_k = dict(enumerate(tau_from_wrench(m) for m in sorted(applied, key=stamp_ns)))
    assert stamp_ns(sorted(applied, key=stamp_ns)[1]) - first[0] > FIRST_COMMAND_WAIT_S * 1e9
    np.testing.assert_array_equal(by_k[0], np.zeros(3))  # no command: the held zero
    np.testing.assert_allclose(by_k[5], PlantConfig().B @ np.array(u))  # then the loop runs
    _, _, values = node.health()
    assert values["deadline_misses"] >= 1
    node.destroy_node()


def test_a_strangers_commands_are_never_applied_and_the_plant_resumes_when_it_is_gone(ros) -> None:
    """A second node publishing thrust/command at the right stamps (9 N each): reported as an
    ERROR naming it, no command applied while it is there (the watchdog's zero thrust), the
    allocator's commands applied again once it is gone."""
    ctx, executor = ros
    node = PlantNode(
        context=ctx,
        namespace="/t_stranger",
        parameter_overrides=start_parameters(mode="realtime", rate_hz=20.0, stranger_action="safe"),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_stranger")
    applied = probe.listen(WrenchStamped, "thrust/applied")
    command = probe.commander()
    names, u, evil = ["stern_port", "stern_starboard", "bow"], [1.0, 1.0, 0.5], [9.0, 9.0, 9.0]
    first: list[int] = []
    intruder: list[Any] = []

    def answer(msg: PoseWithCovarianceStamped) -> None:
        stamp = stamp_ns(msg)
        first.append(first[0] if first else stamp)
        k = (stamp - first[0]) // 50_000_000
        if k == 10:
            stranger = Node("intruder", namespace="/elsewhere", context=ctx)
            pub = stranger.create_publisher(JointState, "/t_stranger/thrust/command", CHAIN_QOS)
            intruder.extend([stranger, pub])
        if intruder and k < 30:
            intruder[1].publish(joint_state_msg(names, evil, stamp))  # first, at the right stamp
        if k == 30 and intruder:
            intruder[0].destroy_node()
            intruder.clear()
        command.publish(joint_state_msg(names, u, stamp))

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    errors: list[str] = []

    def watch() -> bool:
        level, message, _ = node.status()
        if level == DiagnosticStatus.ERROR:
            errors.append(message)
        return len(applied) >= 45

    assert spin_until(executor, watch, timeout_s=15.0)
    taus = [tau_from_wrench(m) for m in applied]
    full, bad = PlantConfig().B @ np.array(u), PlantConfig().B @ np.array(evil)
    assert not any(np.allclose(t, bad) for t in taus)  # never a stranger's command
    assert any(np.allclose(t, 0.0) for t in taus[12:30])  # the safe state meanwhile
    np.testing.assert_allclose(taus[-1], full)  # resumed once it was gone
    assert any(
        "stranger on /t_stranger/thrust/command: /elsewhere/intruder (GID" in e for e in errors
    )
    _, _, values = node.status()
    assert values["stranger_events"] >= 1 and values["ignored_for_strangers[thrust/command]"] > 0
    node.destroy_node()


def test_a_stalled_plant_catches_up_so_its_stamps_stay_on_the_wall_clock(ros) -> None:
    """Realtime 20 Hz; the process does not spin for 1 s (a stall: the timer skips those
    ticks). The plant integrates the ~20 missed periods at the next tick (the watchdog's
    thrust), counts them as deadline misses, and its stamps are back on wall time: the nodes'
    stamp window would otherwise reject a plant that lags."""
    ctx, executor = ros
    node = PlantNode(
        context=ctx,
        namespace="/t_stall",
        parameter_overrides=start_parameters(mode="realtime", rate_hz=20.0),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_stall")
    command = probe.commander()
    seen: list[tuple[int, float]] = []

    def answer(msg: PoseWithCovarianceStamped) -> None:
        seen.append((stamp_ns(msg), time.time()))
        command.publish(joint_state_msg(["stern_port", "stern_starboard", "bow"], [0.1] * 3,
                                        stamp_ns(msg)))  # fmt: skip

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    assert spin_until(executor, lambda: len(seen) >= 20)
    time.sleep(1.0)  # nothing spins: the plant's ticks do not come
    count = len(seen)
    assert spin_until(executor, lambda: len(seen) >= count + 30)
    lag = [wall - stamp * 1e-9 for stamp, wall in seen[count + 25 :]]
    assert max(lag) < 0.15, lag  # within a few periods of the wall clock again
    _, _, values = node.status()
    assert values["catch_ups"] >= 1 and 15 <= values["caught_up_periods"] <= 25, values
    node.destroy_node()


def test_a_thruster_lost_at_run_time_through_the_parameter_service_stops_and_leaves_the_feedback(
    ros,
) -> None:
    # `ros2 param set /csad/plant failed_thrusters "[t4]"` on a running CSAD plant, as the
    # service call it is: the plant stops t4 from its next period, its feedback leaves t4 out,
    # setting it back to none brings it back; a name the vessel lacks is refused by name
    ctx, executor = ros
    scn = load_scenario(SCENARIOS / "csad_calm.yaml")
    values = {k.replace(".", "__"): v for k, v in scn.params["plant"].items()}
    node = PlantNode(
        context=ctx,
        namespace="/t_fail",
        parameter_overrides=start_parameters(**{**values, "mode": "lockstep"}),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_fail")
    for msg_type, topic in (
        (PoseWithCovarianceStamped, "sensors/pose"),
        (PoseStamped, "truth/pose"),
        (WrenchStamped, "thrust/applied"),
    ):
        probe.listen(msg_type, topic)
    feedback = probe.listen(JointState, "thrust/feedback")
    command = probe.commander()
    client = AsyncParameterClient(probe.node, "/t_fail/plant")
    assert client.wait_for_services(timeout_sec=10.0)
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert spin_until(executor, lambda: node.trigger_activate() == TransitionCallbackReturn.SUCCESS)
    names = list(scn.plant.config.thruster_names)
    angles = scn.plant.config.thruster_angles

    def step(k: int) -> JointState:
        command.publish(joint_state_msg(names, [1.0] * 6, k * 20_000_000, angles))
        assert spin_until(executor, lambda: len(feedback) >= k + 2)
        return feedback[k + 1]

    def set_failed(value: list[str]) -> Any:
        future = client.set_parameters(parameters(failed_thrusters=value))
        assert spin_until(executor, future.done)
        return future.result().results[0]

    assert spin_until(executor, lambda: len(feedback) >= 1)
    assert list(step(0).name) == names
    assert set_failed(["t4"]).successful
    lost = step(1)
    assert list(lost.name) == [n for n in names if n != "t4"]  # t4 left out: failed
    assert all(t > 0.0 for t in lost.effort)  # the others still deliver
    refused = set_failed(["bow"])
    assert not refused.successful and "['bow'] are not thrusters" in refused.reason
    assert list(step(2).name) == [n for n in names if n != "t4"]  # the refusal changed nothing
    assert set_failed(["none"]).successful
    assert list(step(3).name) == names
    node.destroy_node()
