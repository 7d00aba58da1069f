"""Bring a dp_hil graph up through ROS 2 lifecycle transitions, and the lifecycle_manager node.

The launcher (`dp-hil run`) and `lifecycle_manager` (for `ros2 launch` and `ros2 run` users)
share this: configure every node, then activate the control side, the recorder and the plant
last. A node refuses activation until its endpoints are matched pairwise (dp_hil.ros.node),
so activation is retried until it succeeds or the deadline passes; every result is checked.
A second graph on the same domain and namespace is refused before any transition is sent (its
services would reach the first graph's nodes). The manager never sends a transition the node's
present state does not have (it asks the state first: deactivating a finished plant is done
already). While the graph runs, `LifecycleSupervisor` watches every node's transition_event
topic: a node that leaves the state the manager wants without the manager asking (a stranger's
`ros2 lifecycle set`, any process's ChangeState request) is an ERROR naming the node and the other
clients of its lifecycle service, and is brought back (dp_hil.graph.lifecycle_policy).
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import State, Transition, TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from dp_hil.graph.lifecycle_policy import Departure, LifecycleWatch, OnDeparture, allowed, path
from dp_hil.graph.lifecycle_policy import State as Primary
from dp_hil.ros.diagnostics import diagnostics_msg
from dp_hil.ros.process import init_process
from dp_hil.ros.qos import DIAGNOSTICS_QOS
from dp_hil.ros.roster import ACTIVATION_ORDER, LOOP
from dp_hil.ros.topics import DIAGNOSTICS
from dp_plant.report import PlantReport

TRANSITIONS = {
    "configure": Transition.TRANSITION_CONFIGURE,
    "activate": Transition.TRANSITION_ACTIVATE,
    "deactivate": Transition.TRANSITION_DEACTIVATE,
    "cleanup": Transition.TRANSITION_CLEANUP,
    "shutdown": Transition.TRANSITION_INACTIVE_SHUTDOWN,
}
SHUTDOWN_FROM = {
    Primary.UNCONFIGURED: Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
    Primary.INACTIVE: Transition.TRANSITION_INACTIVE_SHUTDOWN,
    Primary.ACTIVE: Transition.TRANSITION_ACTIVE_SHUTDOWN,
}
INACTIVE = State.PRIMARY_STATE_INACTIVE
UNCONFIGURED = State.PRIMARY_STATE_UNCONFIGURED
# the state each transition ends in (to tell a lost answer from a transition not made)
TARGETS = {
    "configure": INACTIVE,
    "activate": State.PRIMARY_STATE_ACTIVE,
    "deactivate": INACTIVE,
    "cleanup": UNCONFIGURED,
    "shutdown": State.PRIMARY_STATE_FINALIZED,
}
# lifecycle_msgs/msg/State ids of the primary states
PRIMARY_IDS = {
    State.PRIMARY_STATE_UNCONFIGURED: Primary.UNCONFIGURED,
    State.PRIMARY_STATE_INACTIVE: Primary.INACTIVE,
    State.PRIMARY_STATE_ACTIVE: Primary.ACTIVE,
    State.PRIMARY_STATE_FINALIZED: Primary.FINALIZED,
}
RETRY_S = 0.1
ANSWER_S = 2.0  # a lifecycle answer later than this was lost: look at the state, or ask again
WATCH_PERIOD_S = 1.0  # lifecycle_manager: how often it looks for restarted nodes
DISCOVERY_S = 1.5  # a participant this old has seen the others on the machine (0.1-2 s here)


class LifecycleError(RuntimeError):
    """A transition was refused, or a node did not answer; the message names which."""


class ManagedGraph:
    """Lifecycle clients for the named nodes of `node`'s namespace, advanced by `spin`."""

    def __init__(self, node: Node, names: Sequence[str], spin: Callable[[], None]) -> None:
        self._node = node
        self._spin = spin
        self.names = tuple(names)
        self._change = {n: node.create_client(ChangeState, f"{n}/change_state") for n in names}
        self._get = {n: node.create_client(GetState, f"{n}/get_state") for n in names}
        # told before every request: the state the manager now wants the node in
        self.on_request: Callable[[str, Primary], None] = lambda name, state: None

    def _wait(self, what: str, done: Callable[[], bool], deadline: float) -> None:
        while not done():
            if time.monotonic() > deadline:
                raise LifecycleError(what)
            self._spin()

    def wait_for_services(self, deadline: float) -> None:
        ns = self._node.get_namespace().rstrip("/")

        def missing() -> list[str]:
            return [
                f"{ns}/{n}"
                for n in self.names
                if not (self._change[n].service_is_ready() and self._get[n].service_is_ready())
            ]

        while missing():
            if time.monotonic() > deadline:
                raise LifecycleError(f"no lifecycle services from {missing()}")
            self._spin()

    def refuse_duplicates(
        self, domain_id: int | str, settle_s: float, alive_since: float | None = None
    ) -> None:
        """Refuse if a node name of ours is taken twice: looked for during settle_s, and at
        least until our node has been in discovery for DISCOVERY_S since alive_since (its
        creation, monotonic): a busy machine took longer than 0.25 s to show an older graph."""
        until = time.monotonic() + settle_s
        if alive_since is not None:
            until = max(until, alive_since + DISCOVERY_S)
        taken = self.duplicates()
        while not taken and time.monotonic() < until:
            self._spin()
            taken = self.duplicates()
        if taken:
            raise LifecycleError(
                f"another dp_hil graph is running in namespace {self._node.get_namespace()} on "
                f"ROS_DOMAIN_ID {domain_id} (nodes named {taken} exist twice); stop it, or use "
                "another namespace or domain"
            )

    def duplicates(self) -> list[str]:
        """Our node names that more than one node in this namespace carries."""
        ns = self._node.get_namespace()
        counts = Counter(
            name for name, space in self._node.get_node_names_and_namespaces() if space == ns
        )
        return [n for n in (*self.names, self._node.get_name()) if counts[n] > 1]

    def _call(
        self,
        client: Any,
        request: Any,
        what: str,
        deadline: float,
        lost: Callable[[], Any] | None = None,
    ) -> Any:
        """The answer to request. One that does not come within ANSWER_S was lost (rmw drops a
        response when the client's reader is not matched yet: "failed to send response
        (timeout)", seen with a starved process at start-up): then lost() tells the answer it
        must have been, or None to ask again (without lost: ask again)."""
        while True:
            future = client.call_async(request)
            until = min(deadline, time.monotonic() + ANSWER_S)
            while not future.done() and time.monotonic() < until:
                self._spin()
            if future.done():
                return future.result()
            client.remove_pending_request(future)
            if time.monotonic() > deadline:
                raise LifecycleError(f"{what}: no answer")
            answer = lost() if lost is not None else None
            if answer is not None:
                return answer

    def wait_fresh(self, name: str, deadline: float) -> None:
        """Until a (re)started node answers get_state as unconfigured: right after a node died
        discovery may still show its services, and a request to them is never answered."""
        while True:
            try:
                if self.state(name, min(deadline, time.monotonic() + 1.0)) == UNCONFIGURED:
                    return
            except LifecycleError:
                pass
            if time.monotonic() > deadline:
                raise LifecycleError(f"{name}: no fresh lifecycle services")

    def state(self, name: str, deadline: float) -> int:
        response = self._call(self._get[name], GetState.Request(), f"{name} get_state", deadline)
        return int(response.current_state.id)

    def primary(self, name: str, deadline: float) -> Primary | None:
        """The node's primary state (None: in a transition right now)."""
        return PRIMARY_IDS.get(self.state(name, deadline))

    def transition(self, name: str, transition: str, deadline: float) -> bool:
        """Ask for the transition; True when the node is in its target state afterwards. One
        the node's state has not is never sent: True if the node is there already, else False
        (a finished plant is inactive already; a finalized node has no transitions)."""
        target = PRIMARY_IDS[TARGETS[transition]]
        now = self.primary(name, deadline)
        while now is None:  # in a transition: its outcome first
            if time.monotonic() > deadline:
                raise LifecycleError(f"{name} stayed in a transition")
            self._spin()
            now = self.primary(name, deadline)
        if now == target:
            self.on_request(name, target)
            return True
        if not allowed(now, transition):
            return False
        self.on_request(name, target)
        request = ChangeState.Request()
        request.transition.id = (
            SHUTDOWN_FROM[now] if transition == "shutdown" else TRANSITIONS[transition]
        )

        def lost() -> Any:
            """The node's state says whether the transition happened (its answer was lost):
            the target state is success; anything else, ask again."""
            done = self.state(name, deadline) == TARGETS[transition]
            return ChangeState.Response(success=True) if done else None

        what = f"{name} {transition}"
        response = self._call(self._change[name], request, what, deadline, lost)
        return bool(response.success)

    def transition_until(self, name: str, transition: str, deadline: float) -> None:
        """Retry a refused transition (activation waits for matched endpoints)."""
        while not self.transition(name, transition, deadline):
            if time.monotonic() > deadline:
                raise LifecycleError(
                    f"{self._node.get_namespace().rstrip('/')}/{name} refused to {transition} "
                    "(its log says why)"
                )
            until = time.monotonic() + RETRY_S
            while time.monotonic() < until:
                self._spin()

    def configure_all(self, deadline: float) -> None:
        for name in self.names:
            if not self.transition(name, "configure", deadline):
                raise LifecycleError(
                    f"{self._node.get_namespace().rstrip('/')}/{name} refused to configure "
                    "(its log says why)"
                )

    def activate_all(self, deadline: float, before_plant: Callable[[], None] | None = None) -> None:
        order = [n for n in ACTIVATION_ORDER if n in self.names]
        order += [n for n in self.names if n not in order]
        for name in order:
            if name == "plant" and before_plant is not None:
                before_plant()
            self.transition_until(name, "activate", deadline)


def bring_back(graph: ManagedGraph, name: str, deadline: float) -> None:
    """A node configured and activated again from wherever it is (a restarted one is
    unconfigured, a deactivated one inactive); the rest untouched."""
    state = graph.primary(name, deadline)
    steps = path(state, Primary.ACTIVE) if state is not None else ["configure", "activate"]
    if steps is None:
        raise LifecycleError(f"{name} is {state}: only a new process can bring it back")
    for step in steps:
        if step == "activate":
            graph.transition_until(name, "activate", deadline)
        elif not graph.transition(name, step, deadline):
            raise LifecycleError(f"{name} refused to {step} (its log says why)")


# the lifecycle_msgs TransitionEvent publisher of a managed node: rcl's default QoS
TRANSITION_EVENT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class LifecycleSupervisor:
    """Watches the transition_event topic of every node of a ManagedGraph (and what the manager
    asks for) and brings a node that left the wanted state without being told back.

    report(level, message, values): each departure ("error") and recovery ("ok") for the
    manager's /diagnostics and log. explained(name): a departure the manager accepts (the
    plant deactivating itself when it has finished). lost(name): a finalized node (only a new
    process can bring it back: the launcher kills it and its exit policy takes over).
    on_departure report: the departure is an ERROR and nothing more (the node stays where it
    was sent: e.g. an operator pausing the plant); the wanted state follows it.
    """

    def __init__(
        self,
        node: Node,
        graph: ManagedGraph,
        report: Callable[[str, str, dict[str, Any]], None],
        explained: Callable[[str], bool] = lambda name: False,
        lost: Callable[[str], None] | None = None,
        on_departure: OnDeparture = OnDeparture.RESTORE,
    ) -> None:
        self._node = node
        self._graph = graph
        self._report = report
        self._explained = explained
        self._lost = lost
        self.on_departure = OnDeparture(on_departure)
        self.watch = LifecycleWatch(graph.names)
        graph.on_request = self.watch.want
        self.departures: list[dict[str, Any]] = []  # every departure seen (for the metrics)
        self._subs = [
            node.create_subscription(
                TransitionEvent,
                f"{name}/transition_event",
                self._on_event(name),
                TRANSITION_EVENT_QOS,
            )
            for name in graph.names
        ]

    def _on_event(self, name: str) -> Callable[[TransitionEvent], None]:
        def seen(msg: TransitionEvent) -> None:
            state = PRIMARY_IDS.get(int(msg.goal_state.id))
            if state is None:  # an intermediate state (configuring, activating, ...)
                return
            self.watch.seen(name, state, time.monotonic(), self.requesters(name))

        return seen

    def requesters(self, name: str) -> list[str]:
        """The clients of the node's change_state service other than this manager (who may
        have asked: the request names none)."""
        ns = self._node.get_namespace()
        topic = f"rq{ns.rstrip('/')}/{name}/change_stateRequest"
        ours = (self._node.get_name(), ns)
        return [
            f"{i.node_namespace.rstrip('/')}/{i.node_name}"
            for i in self._node.get_publishers_info_by_topic(topic, no_mangle=True)
            if (i.node_name, i.node_namespace) != ours
        ]

    def supervise(self, timeout_s: float) -> None:
        """Bring back every node whose departure is due (each within timeout_s)."""
        for departure in self.watch.due(time.monotonic()):
            self._remedy(departure, timeout_s)

    def _is_there(self, name: str, wanted: Primary) -> bool:
        """Is the node in the wanted state after all? The event of the manager's own configure
        can arrive after it has asked for the activation (a respawned node's events come in
        a burst once its publisher is matched): the node's answer decides, not the event."""
        try:
            return self._graph.primary(name, time.monotonic() + 1.0) == wanted
        except LifecycleError:
            return False  # no answer: judged by its event

    def _remedy(self, departure: Departure, timeout_s: float) -> None:
        name = departure.node
        wanted = self.watch.wanted[name]
        if self._explained(name):
            self.watch.want(name, departure.state)
            return
        if self._is_there(name, wanted):
            self.watch.remedied(name)
            return
        message = departure.describe(wanted)
        restore = self.on_departure == OnDeparture.RESTORE
        action = "bringing it back" if restore else "reported only"
        self._node.get_logger().error(f"{message}; {action}")
        record = {
            "node": name,
            "state": str(departure.state),
            "requested_by": list(departure.requesters),
            "at_monotonic": departure.at,
        }
        self.departures.append(record)
        self._report("error", message, {"node": name, "state": str(departure.state)})
        self.watch.remedied(name)
        if self.on_departure == OnDeparture.REPORT:
            self.watch.want(name, departure.state)  # it stays there; back when sent back
            return
        if departure.state == Primary.FINALIZED:
            if self._lost is not None:
                self._lost(name)
            return
        started = time.monotonic()
        bring_back(self._graph, name, started + timeout_s)
        record["back_after_s"] = time.monotonic() - departure.at
        self._report("ok", f"{name} {wanted} again", {"node": name})
        self._node.get_logger().info(f"{name} {wanted} again")


class Manager:
    """`lifecycle_manager`: configure and activate the graph of its namespace, then stay and
    supervise it; on SIGINT/SIGTERM the plant's safe state first (thrusters to zero).

    Parameters: node_names (default observer, controller, allocator, plant; add recorder to
    record), timeout_s, on_departure (restore | report). Supervision: a node that leaves active
    without the manager asking (its transition_event) is an ERROR naming who may have asked,
    and is brought back (on_departure restore; report: left where it was sent; the plant's
    own deactivation when it has finished is accepted); every WATCH_PERIOD_S it also asks every
    node's state: one found unconfigured was restarted (`respawn` in the launch file) and is
    configured and activated again, without touching the rest. Each fault and recovery is an
    ERROR/OK status on /diagnostics (dp_hil/lifecycle_manager) and a log line (/rosout).
    """

    def __init__(self, args: Sequence[str] | None) -> None:
        self.stop = init_process(args)
        self.node = Node("lifecycle_manager")
        names = self.node.declare_parameter("node_names", list(LOOP)).value
        self.timeout_s = float(self.node.declare_parameter("timeout_s", 60.0).value)
        on_departure = str(self.node.declare_parameter("on_departure", "restore").value)
        if on_departure not in set(OnDeparture):
            raise ValueError(
                f"lifecycle_manager: parameter on_departure must be one of "
                f"{[str(c) for c in OnDeparture]}, got {on_departure!r}"
            )
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.log = self.node.get_logger()
        self.graph = ManagedGraph(self.node, list(names), self._spin)
        self._events = self.node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._finished: set[str] = set()  # nodes whose report says finished (the plant)
        self.node.create_subscription(
            DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, DIAGNOSTICS_QOS
        )
        self.supervisor = LifecycleSupervisor(
            self.node,
            self.graph,
            self.event,
            explained=lambda name: name in self._finished,
            on_departure=OnDeparture(on_departure),
        )

    def _spin(self) -> None:
        self.executor.spin_once(timeout_sec=0.02)
        if self.stop.requested:
            raise LifecycleError("interrupted")

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.hardware_id != self.node.get_namespace():
                continue
            name = status.name.removeprefix("dp_hil/")
            if name == "plant":
                report = PlantReport.from_values({kv.key: kv.value for kv in status.values})
                if report.finished:
                    self._finished.add(name)

    def event(self, level: str, message: str, values: dict[str, Any]) -> None:
        code = DiagnosticStatus.ERROR if level == "error" else DiagnosticStatus.OK
        self._events.publish(
            diagnostics_msg(self.node, code, "dp_hil/lifecycle_manager", message, values)
        )

    def bring_up(self) -> None:
        deadline = time.monotonic() + self.timeout_s
        self.graph.wait_for_services(deadline)
        self.graph.refuse_duplicates(self.node.context.get_domain_id(), 0.5)
        self.graph.configure_all(deadline)
        self.graph.activate_all(deadline)
        self.log.info(f"graph active: {', '.join(self.graph.names)}")

    def watch(self) -> None:
        while not self.stop.requested:
            until = time.monotonic() + WATCH_PERIOD_S
            while time.monotonic() < until and not self.stop.requested:
                self.executor.spin_once(timeout_sec=0.1)
                self.supervisor.supervise(self.timeout_s)
            for name in self.graph.names:
                self._look_for_restart(name)

    def _look_for_restart(self, name: str) -> None:
        try:
            fresh = self.graph.state(name, time.monotonic() + 0.5) == UNCONFIGURED
        except LifecycleError:
            return  # dead or busy: its services may still be in discovery
        if fresh and self.supervisor.watch.wanted.get(name) == Primary.ACTIVE:
            self.log.error(f"{name} restarted (unconfigured); bringing it up again")
            self.event("error", f"{name} restarted", {"node": name})
            bring_back(self.graph, name, time.monotonic() + self.timeout_s)
            self.log.info(f"{name} active again")
            self.event("ok", f"{name} active again", {"node": name})

    def shut_down(self) -> None:
        """The plant's safe state (a transition only if it is still active), then leave."""
        if "plant" in self.graph.names:
            try:
                self.stop.requested = False
                self.graph.transition("plant", "deactivate", time.monotonic() + 2.0)
            except LifecycleError:
                pass
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        rclpy.try_shutdown()

    def run(self) -> int:
        code = 0
        try:
            self.bring_up()
            self.watch()
        except LifecycleError as exc:
            if str(exc) != "interrupted":
                self.log.error(str(exc))
                code = 1
        finally:
            self.shut_down()
        return code


def manager_main(args: Sequence[str] | None = None) -> int:
    """`lifecycle_manager` (the Manager class says what it does); a bad parameter: exit 2."""
    try:
        manager = Manager(args)
    except ValueError as exc:
        print(f"[dp_hil] invalid parameter: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 2
    return manager.run()


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(manager_main(args))


if __name__ == "__main__":
    main()
