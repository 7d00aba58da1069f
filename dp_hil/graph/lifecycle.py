"""Bring a dp_hil graph up through ROS 2 lifecycle transitions, and the lifecycle_manager node.

The launcher (`dp-hil run`) and `lifecycle_manager` (for `ros2 launch` and `ros2 run` users)
share this: configure every node, then activate the control side, the recorder and the plant
last. A node refuses activation until its endpoints are matched pairwise (dp_hil.ros.node),
so activation is retried until it succeeds or the deadline passes; every result is checked.
A second graph on the same domain and namespace is refused before any transition is sent (its
services would reach the first graph's nodes).
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from dp_hil.ros.node import diagnostics_msg, init_process
from dp_hil.ros.qos import DIAGNOSTICS_QOS
from dp_hil.ros.topics import DIAGNOSTICS

TRANSITIONS = {
    "configure": Transition.TRANSITION_CONFIGURE,
    "activate": Transition.TRANSITION_ACTIVATE,
    "deactivate": Transition.TRANSITION_DEACTIVATE,
    "cleanup": Transition.TRANSITION_CLEANUP,
    "shutdown": Transition.TRANSITION_INACTIVE_SHUTDOWN,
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
RETRY_S = 0.1
ANSWER_S = 2.0  # a lifecycle answer later than this was lost: look at the state, or ask again
WATCH_PERIOD_S = 1.0  # lifecycle_manager: how often it looks for restarted nodes
# the order of activation: the control side first, the recorder, the plant (the clock) last
ACTIVATION_ORDER = ("observer", "controller", "allocator", "recorder", "plant")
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

    def transition(self, name: str, transition: str, deadline: float) -> bool:
        request = ChangeState.Request()
        request.transition.id = TRANSITIONS[transition]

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
    """A restarted node (unconfigured) configured and activated again; the rest untouched."""
    if not graph.transition(name, "configure", deadline):
        raise LifecycleError(f"{name} refused to configure after its restart (its log says why)")
    graph.transition_until(name, "activate", deadline)


def manager_main(args: Sequence[str] | None = None) -> int:
    """`lifecycle_manager`: configure and activate the graph of its namespace, then stay.

    Parameters: node_names (default observer, controller, allocator, plant; add recorder to
    record), timeout_s. While it stays it asks every node's state each WATCH_PERIOD_S: a node
    found unconfigured was restarted (`respawn` in the launch file) and is configured and
    activated again, without touching the rest; each restart and recovery is an ERROR/OK status
    on /diagnostics (dp_hil/lifecycle_manager) and a log line (/rosout). On SIGINT/SIGTERM it
    deactivates the plant (thrusters to zero) first.
    """
    stop = init_process(args)
    node = Node("lifecycle_manager")
    names = node.declare_parameter(
        "node_names", ["observer", "controller", "allocator", "plant"]
    ).value
    timeout_s = float(node.declare_parameter("timeout_s", 60.0).value)
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin() -> None:
        executor.spin_once(timeout_sec=0.02)
        if stop.requested:
            raise LifecycleError("interrupted")

    log = node.get_logger()
    graph = ManagedGraph(node, list(names), spin)
    code = 0
    try:
        deadline = time.monotonic() + timeout_s
        graph.wait_for_services(deadline)
        graph.refuse_duplicates(node.context.get_domain_id(), 0.5)
        graph.configure_all(deadline)
        graph.activate_all(deadline)
        log.info(f"graph active: {', '.join(graph.names)}")
        events = node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)

        def event(level: Any, message: str, **values: Any) -> None:
            events.publish(
                diagnostics_msg(node, level, "dp_hil/lifecycle_manager", message, values)
            )

        while not stop.requested:
            until = time.monotonic() + WATCH_PERIOD_S
            while time.monotonic() < until and not stop.requested:
                executor.spin_once(timeout_sec=0.1)
            for name in graph.names:
                try:
                    fresh = graph.state(name, time.monotonic() + 0.5) == UNCONFIGURED
                except LifecycleError:
                    continue  # dead or busy: its services may still be in discovery
                if fresh:
                    log.error(f"{name} restarted (unconfigured); bringing it up again")
                    event(DiagnosticStatus.ERROR, f"{name} restarted", node=name)
                    bring_back(graph, name, time.monotonic() + timeout_s)
                    log.info(f"{name} active again")
                    event(DiagnosticStatus.OK, f"{name} active again", node=name)
    except LifecycleError as exc:
        if str(exc) != "interrupted":
            log.error(str(exc))
            code = 1
    finally:
        if "plant" in graph.names:
            try:  # safe state first: the thrusters go to zero
                stop.requested = False
                graph.transition("plant", "deactivate", time.monotonic() + 2.0)
            except LifecycleError:
                pass
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(manager_main(args))


if __name__ == "__main__":
    main()
