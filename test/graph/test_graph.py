"""Graph tests: the four nodes as real processes over Fast DDS, started and stopped for real."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import State
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from dp_hil.analysis.runs import load_run
from dp_hil.graph.launcher import RunError, run_graph
from dp_hil.graph.lifecycle import ManagedGraph
from dp_hil.graph.processes import ros_environment, start_node, stop_nodes
from dp_hil.ros.conversions import stamp_ns
from dp_hil.ros.qos import DIAGNOSTICS_QOS
from dp_hil.ros.roster import LOOP
from dp_hil.ros.topics import CONTROL_SIDE, POSE, TRUTH_TOPICS, existing, message_class
from dp_hil.scenario.params_file import params_file_data, params_yaml
from dp_hil.scenario.scenario import load_scenario, merged, read_scenario_data, scenario_from_dict
from dp_hil.sim.closed_loop import simulate
from test.paths import SCENARIOS
from test.ros_helpers import private_context, spin_until

pytestmark = pytest.mark.graph
PAPER = SCENARIOS / "paper.yaml"
SATURATED = PAPER.with_name("paper_saturated.yaml")
SEA = PAPER.with_name("sea_moderate.yaml")


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_lockstep_graph_reproduces_the_in_process_loop_and_is_deterministic(
    tmp_path: Path, domain_id: int
) -> None:
    """With each executor the nodes can spin (events, the default; single)."""
    from dp_common.params import EXECUTORS

    scn = load_scenario(PAPER).with_timing(duration_s=3.0)
    runs = [
        run_graph(scn, "lockstep", tmp_path / kind, domain_id, f"/lock_{kind}", None, executor=kind)
        for kind in EXECUTORS
    ]
    ref = simulate(scn)
    for run in runs:
        assert run.exit_codes == dict.fromkeys([*LOOP, "recorder"], 0)
        traj = run.trajectory
        assert traj.t.shape == ref.t.shape == (scn.steps + 1,)
        for name in ("eta", "nu", "d_hat", "tau_cmd", "u_cmd", "tau_applied", "d_true"):
            np.testing.assert_allclose(
                getattr(traj, name), getattr(ref, name), rtol=0, atol=1e-9, err_msg=name
            )
        # nothing lost: one message per sample on every chain topic
        n = scn.steps
        assert run.counts["state/pose"] == run.counts["state/twist"] == n + 1
        assert run.counts["disturbance/estimate"] == n + 1
        assert run.counts["thrust/applied"] == run.counts["disturbance/truth"] == n
        assert run.metrics["graph"]["lockstep_timeouts"] == 0
    for name in ("eta", "nu", "d_hat", "u_applied"):
        np.testing.assert_array_equal(
            getattr(runs[0].trajectory, name), getattr(runs[1].trajectory, name)
        )


def test_lockstep_graph_reproduces_the_saturated_design_with_all_its_parts(
    tmp_path: Path, domain_id: int
) -> None:
    # qp allocation, eq 24, fuzzy compensator and reference model: every state lives in a node
    data = read_scenario_data(SATURATED)
    scn = scenario_from_dict(
        merged(
            data,
            {
                "allocation": {"method": "qp"},
                "fuzzy": {"enabled": True},
                "reference_model": {"enabled": True},
                "duration_s": 3.0,
            },
        )
    )
    run = run_graph(scn, "lockstep", tmp_path, domain_id, "/sat", progress=None, record=False)
    ref = simulate(scn)
    for name in ("eta", "nu", "d_hat", "tau_cmd", "u_cmd", "tau_applied"):
        np.testing.assert_allclose(
            getattr(run.trajectory, name), getattr(ref, name), rtol=0, atol=1e-9, err_msg=name
        )
    assert run.metrics["graph"]["omega_hat_max_abs"] > 0.0


@pytest.mark.parametrize("source", ["allocated", "commanded"])
def test_lockstep_graph_reproduces_each_observer_thrust_source(
    tmp_path: Path, domain_id: int, source: str
) -> None:
    # a weak stern thruster (3.2 N where the allocator plans with 4 N): applied, allocated and
    # commanded thrust all differ; without recording, so only the observer reads its source
    data = read_scenario_data(SATURATED)
    weak = [dict(t) for t in data["vessel"]["thrusters"]]
    weak[1]["max_thrust_N"] = 3.2
    scn = scenario_from_dict(
        merged(data, {"vessel": {"thrusters": weak}, "observer_thrust": source, "duration_s": 3.0})
    )
    run = run_graph(scn, "lockstep", tmp_path, domain_id, "/src", progress=None, record=False)
    ref = simulate(scn)
    for name in ("eta", "nu", "d_hat", "tau_cmd", "u_cmd", "tau_applied"):
        np.testing.assert_allclose(
            getattr(run.trajectory, name), getattr(ref, name), rtol=0, atol=1e-9, err_msg=name
        )
    assert np.abs(ref.u_applied - ref.u_cmd).max() > 0.1  # the weak thruster did fall short


def test_realtime_graph_topics_types_rates_diagnostics_and_clean_stop(
    tmp_path: Path, domain_id: int
) -> None:
    scn = load_scenario(PAPER).with_timing(rate_hz=50.0, duration_s=1000.0)
    params = scn.graph_parameters("realtime")
    params_file = tmp_path / "params.yaml"
    params_file.write_text(params_yaml(params_file_data(params, "/rt")))
    env = ros_environment(domain_id)
    # as `ros2 launch` users run it: the four nodes and lifecycle_manager bringing them up
    procs = [start_node(n, "/rt", params_file, env, tmp_path) for n in (*LOOP, "lifecycle_manager")]
    try:
        with private_context(domain_id) as ctx:
            node = Node("graph_probe", namespace="/rt", context=ctx)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            arrivals: list[tuple[float, int]] = []
            # volatile, like `ros2 topic hz`: no transient-local history burst on matching
            volatile = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
            node.create_subscription(
                message_class("geometry_msgs/msg/PoseStamped"),
                POSE,
                lambda m: arrivals.append((time.monotonic(), stamp_ns(m))),
                volatile,
            )
            reporters: set[str] = set()
            node.create_subscription(
                DiagnosticArray,
                "/diagnostics",
                lambda m: reporters.update(s.name for s in m.status),
                DIAGNOSTICS_QOS,
            )

            def topics() -> dict[str, list[str]]:
                return dict(node.get_topic_names_and_types())

            # every topic of the table this graph has, but the operator's setpoint
            expected = {
                t.name if t.name.startswith("/") else f"/rt/{t.name}": t.type
                for t in existing(params)
                if t.publisher != "operator"
            }
            assert spin_until(executor, lambda: expected.keys() <= topics().keys(), 30.0), topics()
            for topic, type_name in expected.items():
                assert topics()[topic] == [type_name]
            assert spin_until(executor, lambda: len(arrivals) > 105, 30.0)
            window = np.array(arrivals[-100:], dtype=float)
            # the loop's period: the median arrival interval (one scheduling stall of this VM
            # moves the mean, not the median; timing figures are `dp-hil run`'s, not a test's)
            rate = 1.0 / float(np.median(np.diff(window[:, 0])))
            assert rate == pytest.approx(50.0, rel=0.1)
            # stamps: k * period (as integers: a float64 of ~1.8e18 ns rounds to 256 ns, and
            # round-half-even made it 19999744 / 20000256 for one epoch in CI)
            stamps = np.array([stamp for _, stamp in arrivals[-100:]], dtype=np.int64)
            np.testing.assert_array_equal(np.diff(stamps), 20_000_000)
            names = {f"dp_hil/{n}" for n in LOOP}
            assert spin_until(executor, lambda: names <= reporters, 10.0), reporters
            executor.shutdown()
            node.destroy_node()
    finally:
        codes = stop_nodes(procs)
    assert codes == dict.fromkeys((*LOOP, "lifecycle_manager"), 0)
    assert all(_gone(p.popen.pid) for p in procs)


def test_a_node_that_dies_is_reported_and_the_others_are_stopped(
    tmp_path: Path, domain_id: int
) -> None:
    scn = load_scenario(PAPER).with_timing(duration_s=2.0)
    with pytest.raises(RunError, match=r"node controller exited with code 2") as err:
        run_graph(
            scn,
            "lockstep",
            tmp_path,
            domain_id,
            "/dies",
            progress=None,
            param_overrides={"controller": {"gains.K1": [0.2, 2.0, 2.0]}},
        )
    assert "K1 violates the closed-loop condition" in str(err.value)
    logs = {p.stem: p.read_text() for p in (tmp_path / "logs").glob("*.log")}
    assert set(logs) == {*LOOP, "recorder"}


def test_lockstep_graph_reproduces_a_true_vessel_that_differs_from_the_model(
    tmp_path: Path, domain_id: int
) -> None:
    scn = load_scenario(PAPER.with_name("cs2_full_model.yaml")).with_timing(duration_s=3.0)
    assert scn.plant.config.model.M[1, 2] != scn.controller.config.law.model.M[1, 2]
    run = run_graph(scn, "lockstep", tmp_path, domain_id, "/full", progress=None, record=False)
    ref = simulate(scn)
    for name in ("eta", "nu", "d_hat", "tau_cmd", "u_cmd", "tau_applied"):
        np.testing.assert_allclose(
            getattr(run.trajectory, name), getattr(ref, name), rtol=0, atol=1e-9, err_msg=name
        )


def test_lifecycle_of_real_processes_deactivate_is_zero_thrust_and_a_second_graph_is_refused(
    tmp_path: Path, domain_id: int
) -> None:
    rate = 20.0
    period = 1.0 / rate
    scn = load_scenario(PAPER).with_timing(rate_hz=rate, duration_s=1000.0)
    params_file = tmp_path / "params.yaml"
    params_file.write_text(params_yaml(params_file_data(scn.graph_parameters("realtime"), "/lc")))
    env = ros_environment(domain_id)
    procs = [start_node(n, "/lc", params_file, env, tmp_path) for n in LOOP]
    try:
        with private_context(domain_id) as ctx:
            node = Node("lifecycle_probe", namespace="/lc", context=ctx)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            # (arrival, stamp, [X, Y]) of thrust/applied; stamps of state/pose
            applied: list[tuple[float, int, np.ndarray]] = []
            poses: list[int] = []
            volatile = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            node.create_subscription(
                message_class("geometry_msgs/msg/WrenchStamped"),
                "thrust/applied",
                lambda m: applied.append(
                    (time.monotonic(), stamp_ns(m), np.array([m.wrench.force.x, m.wrench.force.y]))
                ),
                volatile,
            )
            node.create_subscription(
                message_class("geometry_msgs/msg/PoseStamped"),
                POSE,
                lambda m: poses.append(stamp_ns(m)),
                volatile,
            )
            graph = ManagedGraph(node, list(LOOP), lambda: executor.spin_once(0.01))

            def states() -> dict[str, int]:
                return {n: graph.state(n, time.monotonic() + 10.0) for n in LOOP}

            graph.wait_for_services(time.monotonic() + 30.0)
            assert set(states().values()) == {State.PRIMARY_STATE_UNCONFIGURED}
            graph.configure_all(time.monotonic() + 10.0)
            assert set(states().values()) == {State.PRIMARY_STATE_INACTIVE}
            graph.activate_all(time.monotonic() + 30.0)
            assert set(states().values()) == {State.PRIMARY_STATE_ACTIVE}
            # the paper's transient: tens of N (the first samples may be the watchdog's zero
            # thrust when a process of this VM stalls at start-up)
            assert spin_until(
                executor, lambda: any(np.abs(a[2]).max() > 1.0 for a in applied), 30.0
            ), applied[-5:]

            # deactivate the plant: the period in progress is completed with zero thrust
            in_progress = poses[-1]  # the plant may be one sample further
            asked = time.monotonic()
            assert graph.transition("plant", "deactivate", asked + 10.0)
            assert spin_until(executor, lambda: any(not np.any(a[2]) for a in applied), 5.0), (
                "no zero thrust after deactivate"
            )
            zero = next(a for a in applied if not np.any(a[2]))
            # the plant's period in progress: the probe's last state/pose is one hop behind the
            # plant and, on this loaded VM, up to a few periods late; the wall time below is the
            # within-one-period check
            assert in_progress <= zero[1] <= in_progress + 3 * round(1e9 * period)
            assert all(np.abs(a[2]).max() > 0.0 for a in applied if a[1] < zero[1])
            assert zero[0] - asked < 0.5, zero[0] - asked  # wall time: one period + delivery
            assert states()["plant"] == State.PRIMARY_STATE_INACTIVE
            paused = len(applied)
            spin_until(executor, lambda: False, 3 * period)
            assert len(applied) == paused  # inactive: no stepping
            # reactivate: the loop resumes with the control side's commands
            graph.transition_until("plant", "activate", time.monotonic() + 10.0)
            assert spin_until(executor, lambda: len(applied) >= paused + 12, 10.0)
            assert np.abs(applied[-1][2]).max() > 0.0
            resumed = np.array([a[0] for a in applied[paused + 1 :]])
            assert np.median(np.diff(resumed)) == pytest.approx(period, rel=0.25)  # full rate

            # a second graph on the same domain and namespace is refused, this one runs on
            with pytest.raises(RunError, match="another dp_hil graph is running in namespace /lc"):
                run_graph(
                    scn.with_timing(duration_s=1.0),
                    "lockstep",
                    tmp_path / "second",
                    domain_id,
                    "/lc",
                    progress=None,
                )
            count = len(applied)
            assert spin_until(executor, lambda: len(applied) >= count + 5, 10.0)
            # the refused graph's nodes (same names) leave discovery before this graph's
            # services are called again: a request must not go to a server that is gone
            assert spin_until(executor, lambda: not graph.duplicates(), 10.0), graph.duplicates()
            assert states()["plant"] == State.PRIMARY_STATE_ACTIVE

            for name in ("plant", "allocator", "controller", "observer"):
                assert graph.transition(name, "deactivate", time.monotonic() + 10.0)
                assert graph.transition(name, "cleanup", time.monotonic() + 10.0)
            assert set(states().values()) == {State.PRIMARY_STATE_UNCONFIGURED}
            executor.shutdown()
            node.destroy_node()
    finally:
        codes = stop_nodes(procs)
    assert codes == dict.fromkeys(LOOP, 0)


def test_lockstep_graph_reproduces_the_sea_with_noisy_sensors_and_the_bag_keeps_the_seed(
    tmp_path: Path, domain_id: int
) -> None:
    """Bias, current, wind, waves and measured sensors (noise, 10 Hz, dropouts) with the passive
    observer: the graph equals the in-process loop within 1e-9; another seed, another run."""
    sea = load_scenario(SEA).with_timing(duration_s=3.0)
    run = run_graph(sea, "lockstep", tmp_path, domain_id, "/sea", progress=None)
    ref = simulate(sea)
    deviation = run.trajectory.max_deviation(ref)
    assert max(deviation.values()) < 1e-9, deviation  # every signal, truth and estimate
    assert np.ptp(ref.d_true, axis=0).min() > 0.0  # the disturbance does vary
    assert not np.array_equal(ref.eta_hat, ref.eta)  # the control side saw measurements
    recorded = load_run(run.out_dir / "bag")
    assert recorded.params["plant"]["environment.seed"] == 1
    assert recorded.trajectory.max_deviation(ref)["environment"] < 1e-9  # parts in the bag
    other = simulate(sea.with_params({"plant": {"environment.seed": 2}}))
    assert np.abs(other.d_true - ref.d_true).max() > 1e-3  # another seed, another sea
    assert np.abs(other.eta_hat - ref.eta_hat).max() > 1e-4  # and other sensor noise


def test_no_control_side_node_subscribes_to_the_truth(tmp_path: Path, domain_id: int) -> None:
    """The running nodes' own subscriptions, as the ROS graph reports them: the control side
    reads sensors/*, never truth/* or disturbance/truth, which only the plant publishes."""
    scn = load_scenario(SEA).with_timing(duration_s=1.0)
    params_file = tmp_path / "params.yaml"
    params_file.write_text(params_yaml(params_file_data(scn.graph_parameters("lockstep"), "/tr")))
    env = ros_environment(domain_id)
    procs = [start_node(n, "/tr", params_file, env, tmp_path) for n in LOOP]
    try:
        with private_context(domain_id) as ctx:
            node = Node("truth_probe", namespace="/tr", context=ctx)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            graph = ManagedGraph(node, list(LOOP), lambda: executor.spin_once(0.01))
            graph.wait_for_services(time.monotonic() + 30.0)
            graph.configure_all(time.monotonic() + 10.0)  # endpoints exist once configured

            def subscribed(name: str) -> set[str]:
                return {t for t, _ in node.get_subscriber_names_and_types_by_node(name, "/tr")}

            def published(name: str) -> set[str]:
                return {t for t, _ in node.get_publisher_names_and_types_by_node(name, "/tr")}

            truth = {f"/tr/{t}" for t in TRUTH_TOPICS}
            assert spin_until(executor, lambda: truth <= published("plant"), 20.0)
            assert spin_until(executor, lambda: "/tr/sensors/pose" in subscribed("observer"), 20.0)
            for name in CONTROL_SIDE:
                reads = subscribed(name)
                assert reads and not reads & truth, (name, sorted(reads))
            assert "/tr/state/pose" in subscribed("controller")
            executor.shutdown()
            node.destroy_node()
    finally:
        codes = stop_nodes(procs)
    assert codes == dict.fromkeys(LOOP, 0)


def test_lockstep_graph_reproduces_the_pid_baseline(tmp_path: Path, domain_id: int) -> None:
    data = merged(read_scenario_data(PAPER), {"control_law": "pid", "observer": "none"})
    scn = scenario_from_dict({**data, "duration_s": 3.0})
    run = run_graph(scn, "lockstep", tmp_path, domain_id, "/pid", progress=None, record=False)
    ref = simulate(scn)
    for name in ("eta", "nu", "tau_cmd", "u_cmd", "tau_applied"):
        np.testing.assert_allclose(
            getattr(run.trajectory, name), getattr(ref, name), rtol=0, atol=1e-9, err_msg=name
        )


def test_a_setpoint_changed_mid_run_is_analysed_like_with_like(
    tmp_path: Path, domain_id: int
) -> None:
    """An operator's new setpoint during `dp-hil run`, sent as `ros2 topic pub --once` does (a
    volatile publisher, one message, gone at once): the run ends rc 0, the bag's metrics equal
    the live run's against the setpoint the bag ends with, and the bag holds every setpoint the
    controller acted on (control/setpoint), stamped with the sample it took effect at."""
    import subprocess
    import sys

    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message

    from dp_hil.bag.bagfile import read_bag
    from dp_hil.ros.conversions import eta_from_pose, pose_msg
    from dp_hil.ros.qos import SETPOINT_LIVE_QOS

    env = {**os.environ, **ros_environment(domain_id, 0)}
    cmd = [sys.executable, "-m", "dp_hil", "run", str(PAPER), "--mode", "lockstep"]
    cmd += ["--duration", "8", "--namespace", "/spc", "--out", str(tmp_path / "run"), "--quiet"]
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        with private_context(domain_id) as ctx:
            node = Node("operator", namespace="/spc", context=ctx)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            pub = node.create_publisher(PoseStamped, "setpoint", SETPOINT_LIVE_QOS)
            assert spin_until(executor, lambda: pub.get_subscription_count() >= 1, 60.0)
            time.sleep(2.0)  # the run is under way
            pub.publish(pose_msg([8.0, 9.0, 0.2], 0))
            spin_until(executor, lambda: False, 0.2)
            node.destroy_publisher(pub)
            out, _ = proc.communicate(timeout=120)
            executor.shutdown()
            node.destroy_node()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert "metrics read back from the bag equal the live run" in out, out
    np.testing.assert_allclose(load_run(tmp_path / "run" / "bag").eta_d, [8.0, 9.0, 0.2])
    taken = [
        deserialize_message(m.data, PoseStamped)
        for m in read_bag(tmp_path / "run" / "bag").by_topic("/spc/control/setpoint")
    ]
    assert len(taken) == 2  # the scenario's, then the operator's
    np.testing.assert_allclose(eta_from_pose(taken[0]), [10.0, 10.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(eta_from_pose(taken[1]), [8.0, 9.0, 0.2], atol=1e-12)
    assert stamp_ns(taken[0]) == 0 and stamp_ns(taken[1]) > 0  # the sample it took effect at


def test_lifecycle_manager_on_a_finished_graph_stops_with_every_process_exiting_0(
    tmp_path: Path, domain_id: int
) -> None:
    """Issue 22, case 2: the four nodes and `lifecycle_manager` started as `ros2 run` starts
    them, with a params file whose plant has duration_s > 0 (what `dp-hil params` writes):
    the plant finishes and deactivates itself, the manager accepts it (no bring-back); SIGINT
    to the manager then sends no deactivate to the inactive plant; SIGINT to the nodes; every
    process exits 0 and no log has a FATAL."""
    import signal

    scn = load_scenario(PAPER).with_timing(duration_s=3.0, rate_hz=20.0)
    ns = "/mgr"
    params = tmp_path / "params.yaml"
    params.write_text(params_yaml(params_file_data(scn.graph_parameters("realtime"), ns)))
    env = ros_environment(domain_id, 0)
    nodes = [start_node(n, ns, params, env, tmp_path) for n in LOOP]
    manager = start_node("lifecycle_manager", ns, params, env, tmp_path)
    try:
        with private_context(domain_id) as ctx:
            node = Node("watcher", namespace=ns, context=ctx)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            graph = ManagedGraph(node, ["plant"], lambda: executor.spin_once(timeout_sec=0.05))
            graph.wait_for_services(time.monotonic() + 60.0)
            finished = False
            deadline = time.monotonic() + 60.0
            while not finished and time.monotonic() < deadline:
                finished = "finished:" in (tmp_path / "plant.log").read_text()
                executor.spin_once(timeout_sec=0.2)
            assert finished, (tmp_path / "plant.log").read_text()[-2000:]
            spin_until(executor, lambda: False, 1.5)  # the manager sees it deactivated
            assert graph.state("plant", time.monotonic() + 5.0) == State.PRIMARY_STATE_INACTIVE
            executor.shutdown()
            node.destroy_node()
        os.killpg(manager.popen.pid, signal.SIGINT)
        assert manager.popen.wait(timeout=20) == 0, manager.tail()
    finally:
        codes = stop_nodes([*nodes, manager])
    assert codes == dict.fromkeys(codes, 0), codes
    for log in tmp_path.glob("*.log"):
        assert "[FATAL]" not in log.read_text(), (log.name, log.read_text()[-2000:])
    assert (
        "went inactive without the manager asking"
        not in (tmp_path / "lifecycle_manager.log").read_text()
    )


@pytest.mark.parametrize("policy", ["respawn", "continue", "abort"])
def test_a_killed_controller_is_respawned_and_control_resumes_or_the_run_aborts(
    tmp_path: Path, domain_id: int, policy: str
) -> None:
    """kill -9 of the controller 3 s into a realtime run: respawned, the plant's watchdog held
    zero thrust meanwhile, the run finishes with every sample and both events in the bag; with
    abort the run ends with the exit named."""
    import subprocess
    import threading

    from dp_hil.bag.bagfile import read_bag

    ns = f"/kill_{policy}"
    # respawn: room for a slow one (mostly 1.5-3.5 s; once 9.85 s in a fresh clone's make test,
    # the new process up at once but its lifecycle services unanswered) and control after it
    duration_s = 22.0 if policy == "respawn" else 12.0
    scn = load_scenario(PAPER).with_timing(duration_s=duration_s, rate_hz=20.0)
    pattern = f"__ns:={ns} -r __node:=controller"
    done = threading.Event()  # the run is over: the killer stops waiting

    def kill_3_s_into_the_run() -> None:  # not 3 s after the call: bring-up takes its time
        plant_log = tmp_path / "logs" / "plant.log"
        while not done.wait(0.05):
            if plant_log.exists() and "starting:" in plant_log.read_text(errors="replace"):
                if not done.wait(3.0):
                    subprocess.run(["pkill", "-9", "-f", pattern])
                return

    killer = threading.Thread(target=kill_3_s_into_the_run, daemon=True)
    killer.start()
    try:
        if policy == "abort":
            with pytest.raises(RunError, match="node controller exited with code -9"):
                run_graph(scn, "realtime", tmp_path, domain_id, ns, None, on_node_exit=policy)
            return
        result = run_graph(scn, "realtime", tmp_path, domain_id, ns, None, on_node_exit=policy)
    finally:
        done.set()  # stops the killer if it has not fired
        killer.join(timeout=5.0)
    events = result.metrics["graph"]["node_events"]
    if policy == "continue":  # no controller any more: the watchdog's zero thrust to the end
        assert [e["message"] for e in events] == ["controller exited with code -9"]
        assert len(result.trajectory.t) == scn.steps + 1  # the plant finished
        after = events[0]["sample"] + 3
        np.testing.assert_array_equal(result.trajectory.tau_applied[after:], 0.0)
        return
    assert [e["message"] for e in events] == [
        "controller exited with code -9",
        "controller respawned and active",
    ]
    assert result.metrics["graph"]["watchdog_events"] >= 1
    assert len(result.trajectory.t) == scn.steps + 1
    # control resumed: the error shrinks after the respawn (7.07 m at the start)
    back = next(e["sample"] for e in events if "respawned" in e["message"])
    assert back < scn.steps - 5 * 20, (
        f"respawned at sample {back} of {scn.steps}: too late to judge"
    )
    error = np.hypot(*(result.trajectory.eta[:, :2] - scn.eta_d[:2]).T)
    assert error[-1] < 0.8 * error[back], (error[back], error[-1])
    in_bag = [
        m for m in read_bag(tmp_path / "bag").by_topic("/diagnostics") if b"launcher" in m.data
    ]
    assert len(in_bag) == 2
    assert (tmp_path / "logs" / "controller.1.log").exists()
