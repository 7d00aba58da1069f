"""What every dp_hil node shares: a ROS 2 managed (lifecycle) node with the parameter bridge,
endpoints from the topic table, 1 Hz diagnostics, input checks and staleness.

The control plane is ROS's own lifecycle (`ros2 lifecycle get/set`, or the launcher and
`lifecycle_manager` for whole graphs):
- construct (unconfigured): parameters declared and validated; a bad one ends the process
  with exit code 2 and the parameter named;
- configure: endpoints created from the topic table;
- activate: refused (FAILURE, so the node stays inactive and the manager retries) until every
  endpoint is matched pairwise with the peers the table requires; then the node works;
- deactivate: the node's safe state (the plant applies zero thrust); inputs are ignored;
- cleanup: endpoints destroyed;
- shutdown: the safe state first (as deactivate), then the process exits (a finalized node has
  nothing left to do; the launcher or `respawn` starts a new one).
Diagnostics report; they never command. A node that is not active says so (WARN).

Any process on the domain may call a node's lifecycle services. A request for a transition the
node's state does not have is refused (`success: false`) and logged with the other clients of
the service (who may have asked: this rclpy hands the callback no requester), never raised into
the executor. With lifecycle_from manager the node takes transitions only while the graph's
manager (`dp_hil_launcher` or `lifecycle_manager` of its namespace) is the only client of its
change_state service; a request while another client is there, or while the clients are not
known yet, is refused and logged as an ERROR naming them (docs/security.md says what this can
and cannot tell without DDS-Security).

One source per chain input (dp_hil.ros.sources): a chain topic has one publisher, the node
the topic table names, in this namespace; anything else on it is an ERROR naming each endpoint,
and with stranger_action safe the input is ignored while it lasts (downstream the plant's
watchdog applies its safe action). Activation waits until every source is identified.

Time: a node's time (its stamp window, its diagnostics' stamps) is its ROS clock: wall time, or
/clock with use_sim_time. On the wall clock an input is fresh within the window of the clock as
it reads now or of the steady wall clock (the wall time at start carried on by the monotonic
clock), so a step of the wall clock either way cannot wedge the loop (dp_hil.ros.freshness);
use_sim_time cannot change while the node is active. clock_offset_s (run time only) shifts the
node's wall clock, to rehearse a clock step without touching the machine's. With
sample_clock (what `dp-hil run --mode lockstep` sets instead of use_sim_time) it is the
samples' own time: the plant's is the stamp of its sample in progress, a control-side node's the
newest stamp it has accepted on a chain input. No node then reads
/clock (the plant still publishes it, for the bag and for ROS tools): each /clock reader cost
every step a delivery and a wake-up (docs/performance.md).

The process around a node (signals, executor, profiling, exit): dp_hil.ros.process.
"""

from __future__ import annotations

import functools
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.srv import ChangeState
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType, ROSClock
from rclpy.event_handler import (
    QoSLivelinessChangedInfo,
    QoSRequestedIncompatibleQoSInfo,
    SubscriptionEventCallbacks,
)
from rclpy.executors import Executor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import QoSPolicyKind, QoSProfile
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.serialization import serialize_message
from rclpy.subscription import Subscription

from dp_common.choices import LifecycleFrom, StrangerAction, values
from dp_common.params import ChainInputs, NodeContract
from dp_hil.ros.checks import header_problem, value_problem
from dp_hil.ros.diagnostics import ERROR, OK, WARN, diagnostics_msg
from dp_hil.ros.freshness import Freshness, SteadyWall, Verdict
from dp_hil.ros.param_bridge import ParameterBridge
from dp_hil.ros.qos import DIAGNOSTICS_QOS, PROFILES, copy_of
from dp_hil.ros.roster import MANAGERS
from dp_hil.ros.sources import Source, Sources, endpoint_name
from dp_hil.ros.topics import (
    BY_NAME,
    DIAGNOSTICS,
    NODES,
    SENSOR_PATH,
    message_class,
    publications,
)

T = TypeVar("T", bound=ChainInputs)  # every node's settings say what it does with its inputs
ONCE_WINDOW_S = 1.0  # a topic read twice: the same message through both readers within this

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE
# An input older than this [s, wall] is reported stale once the node has received it.
STALE_AFTER_S = 1.0
SAMPLE_CLOCK = "sample_clock"
LIFECYCLE_FROM = "lifecycle_from"
LIFECYCLE_FROM_CHOICES = values(LifecycleFrom)
CLOCK_OFFSET = "clock_offset_s"
CLOCK_OFFSET_DOC = (
    "HIL rehearsal, set at run time: the node reads its wall clock as the system clock + this "
    "[s]; a change is a step of its clock (set it on every node at once to rehearse a step of "
    "the machine's clock, e.g. NTP; on some to rehearse one host's)"
)
LIFECYCLE_FROM_DOC = (
    "who may request lifecycle transitions: any (any client of the lifecycle services) or "
    "manager (only while the graph's manager, dp_hil_launcher or lifecycle_manager of this "
    "namespace, is the only client of change_state; see docs/security.md)"
)
SAMPLE_CLOCK_DOC = (
    "the node's time is the samples' (the plant: its sample in progress; else the newest "
    "accepted chain input stamp) instead of its ROS clock, so it needs no /clock; "
    "`dp-hil run --mode lockstep` sets it (use_sim_time must then be false)"
)


@dataclass(slots=True)
class _Reader:
    """What the messages of one subscription go through before its callback."""

    topic: str
    chain: bool  # a chain input: its accepted stamps advance the node's sample clock
    callback: Callable[[Any], None]
    stamp_window: bool  # judged against the node's clock (a sample, not an operator command)
    on_invalid: Callable[[Any], None] | None
    once: bool  # the topic has two readers; a message both deliver is taken once
    source: Source | None = None  # its one publisher (a chain input)


class DpNode(LifecycleNode, Generic[T]):
    """Base of the dp_hil nodes. Subclasses implement the lifecycle hooks configure(),
    activate(), deactivate() and health() (their diagnostics).

    Endpoints are created with publisher / subscription, which take the message type and QoS
    from the topic table and record how many peers each must be matched with before the node
    may be activated.
    """

    def __init__(self, name: str, contract: NodeContract[T], **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.params = ParameterBridge(self, contract, self.on_settings)
        self._declare_node_parameters(name)
        self._refuse_unknown_parameters(name, contract)
        self._steady_wall = SteadyWall(time.time_ns(), time.monotonic_ns())
        window = self.params.settings.input_stamp_window_s
        self._freshness = Freshness(round(window * 1e9))  # newest_ns: the sample clock
        self._lifecycle_request = self._service_change_state.callback
        self._service_change_state.callback = self._on_change_state
        self.lifecycle_refusals = 0
        self.active = False
        self._inputs: dict[str, float | None] = {}
        self._links: list[tuple[str, Callable[[], int], int]] = []
        self._endpoints: list[Publisher | Subscription] = []
        self._reported_unmatched: list[str] | None = None
        self._rejected: dict[str, int] = {}  # topic -> input messages rejected by the checks
        self._last_rejection = ""
        self._rejection_kinds: dict[str, str] = {}  # topic -> the last reason's kind
        self._sources = Sources(self, lambda: self._safe_from_strangers)
        self._readers: dict[str, _Reader] = {}  # topic -> what its messages go through
        # a topic with two readers -> (monotonic time, CDR) of the messages taken lately
        self._recent_messages: dict[str, list[tuple[float, bytes]]] = {}
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self.publish_diagnostics, clock=self.steady)
        self.create_timer(0.25, self._sources.look, clock=self.steady)

    def _declare_node_parameters(self, name: str) -> None:
        """What every node has besides its contract: sample_clock and lifecycle_from (read
        only), clock_offset_s (run time), and the guard on ROS's own use_sim_time."""
        self.declare_parameter(
            SAMPLE_CLOCK,
            False,
            ParameterDescriptor(description=SAMPLE_CLOCK_DOC, read_only=True),
        )
        self.sample_clock = bool(self.get_parameter(SAMPLE_CLOCK).value)
        if self.sample_clock and self.get_parameter("use_sim_time").value:
            raise ValueError(
                f"{name}: {SAMPLE_CLOCK} and use_sim_time exclude each other (the samples are "
                "the clock, or /clock is)"
            )
        self.lifecycle_from = str(
            self.declare_parameter(
                LIFECYCLE_FROM,
                "any",
                ParameterDescriptor(description=LIFECYCLE_FROM_DOC, read_only=True),
            ).value
        )
        if self.lifecycle_from not in LIFECYCLE_FROM_CHOICES:
            raise ValueError(
                f"{name}: parameter {LIFECYCLE_FROM} must be one of "
                f"{list(LIFECYCLE_FROM_CHOICES)}, got {self.lifecycle_from!r}"
            )
        self._clock_offset_ns = 0
        self.declare_parameter(CLOCK_OFFSET, 0.0, ParameterDescriptor(description=CLOCK_OFFSET_DOC))
        self.add_on_set_parameters_callback(self._guard_node_parameters)
        self.add_post_set_parameters_callback(self._apply_node_parameters)

    def _refuse_unknown_parameters(self, name: str, contract: NodeContract[T]) -> None:
        """A typo in a params file would otherwise be ignored silently."""
        unknown = sorted(
            n
            for n in self._parameter_overrides
            if n not in self._parameters and not n.startswith("qos_overrides.")
        )
        if unknown:
            raise ValueError(
                f"{name}: unknown parameter(s) {unknown}; the node's parameters are "
                f"`ros2 param list` / {contract.node_name}'s contract"
            )

    @property
    def _safe_from_strangers(self) -> bool:
        """stranger_action safe: a chain input with a stranger on it is ignored."""
        return self.settings.stranger_action == StrangerAction.SAFE

    @property
    def log(self) -> RcutilsLogger:
        logger: RcutilsLogger = self.get_logger()  # type: ignore[no-untyped-call]
        return logger

    # --- endpoints from the topic table -------------------------------------------------
    def publisher(self, topic: str, readers: int | None = None) -> Publisher:
        """A publisher of a table topic; readers: peers to match (default: the table's)."""
        row = BY_NAME[topic]
        if readers is None:
            readers = dict((t.name, n) for t, n in self.table_publications()).get(topic, 0)
        pub = self.create_publisher(
            message_class(row.type),
            topic,
            copy_of(PROFILES[row.qos]),  # rclpy writes qos_overrides into the profile
            qos_overriding_options=_overridable(topic),
        )
        self._endpoints.append(pub)
        if readers > 0:
            self._links.append((f"{topic} (readers)", pub.get_subscription_count, readers))
        return pub

    def subscription(
        self,
        topic: str,
        callback: Callable[[Any], None],
        writers: int = 1,
        stamp_window: bool = True,
        on_invalid: Callable[[Any], None] | None = None,
        qos: QoSProfile | None = None,
        quiet_incompatible: bool = False,
        once: bool = False,
        source: str | None = None,
    ) -> Subscription:
        """A subscription of a table topic; every message is checked first (`checks`: stamp
        window, frame, finite values) and a rejected one is counted, reported and never
        handed to the callback. stamp_window False: an operator's command (the setpoint), not
        a sample: any stamp. on_invalid: called with a message whose header is right but whose
        values are not (its stamp still marks a sample; the values must not be used). qos: a
        profile other than the table's (a second reader of the topic); quiet_incompatible: a
        publisher this reader cannot match is logged at debug level, not as a warning. once: the
        topic has two readers (both once=True); a message both deliver is taken once."""
        row = BY_NAME[topic]
        reader = _Reader(topic, row.chain, callback, stamp_window, on_invalid, once)
        watched = source is not None or row.publisher in NODES  # source: not the table's
        sub = self.create_subscription(
            message_class(row.type),
            topic,
            functools.partial(self._through_checks, reader),
            copy_of(qos or PROFILES[row.qos]),
            qos_overriding_options=_overridable(topic) if qos is None else None,
            event_callbacks=self._event_callbacks(topic, reader, quiet_incompatible, watched),
        )
        self._endpoints.append(sub)
        if watched:
            reader.source = self._sources.watch(topic, source or row.publisher, sub)
        self._readers[topic] = reader
        if writers > 0:
            self._links.append((f"{topic} (writers)", sub.get_publisher_count, writers))
        return sub

    def _through_checks(self, reader: _Reader, msg: Any) -> None:
        """Every message of a subscription: its source, then the checks; only a message that
        passes them all reaches the node's callback."""
        topic = reader.topic
        if reader.source is not None and not self._sources.trusted(reader.source):
            return
        if reader.once and self._seen_through_the_other_reader(topic, serialize_message(msg)):
            return
        reason = header_problem(msg, 0, 0.0)  # a valid stamp, the right frame
        if reason is not None:
            self._reject(topic, reason)
            return
        header = getattr(msg, "header", None)
        verdict, stamp_ns = Verdict.FRESH, 0
        if header is not None and reader.stamp_window:
            stamp_ns = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
            verdict, reason = self._judge(stamp_ns)
            if verdict in (Verdict.STALE, Verdict.FUTURE):
                self._reject(topic, reason)
                return
        problem = value_problem(msg)
        if problem is not None:
            self._reject(topic, problem)
            if reader.on_invalid is not None:
                reader.on_invalid(msg)
            return
        self._rejection_kinds.pop(topic, None)  # an episode of rejections is over
        if header is not None and reader.stamp_window and reader.chain:
            if verdict is Verdict.NEW_TIMELINE:
                self.log.warning(f"{topic}: {reason}; restarting from it")
                self.new_timeline()
            self._freshness.taken(stamp_ns, verdict)
        reader.callback(msg)

    def _seen_through_the_other_reader(self, topic: str, data: bytes) -> bool:
        """A topic read twice (once=True): the message equal byte for byte to one taken within
        ONCE_WINDOW_S is the same message through the other reader (a later resend of the same
        value is taken again)."""
        now = time.monotonic()
        taken = self._recent_messages.get(topic, [])
        recent = [(t, d) for t, d in taken if now - t < ONCE_WINDOW_S]
        seen = any(d == data for _, d in recent)
        self._recent_messages[topic] = recent if seen else [*recent, (now, data)]
        return seen

    def _event_callbacks(
        self, topic: str, reader: _Reader, quiet_incompatible: bool, watched: bool
    ) -> SubscriptionEventCallbacks | None:
        """quiet_incompatible: a publisher this reader cannot match is a debug line (rclpy's
        default: a warning). watched (a chain input under the one-source rule): a change of its
        publishers' liveliness (a killed one lost it) makes the rule look again."""

        def incompatible(event: QoSRequestedIncompatibleQoSInfo) -> None:
            self.log.debug(
                f"{topic}: a publisher this reader cannot match (policy "
                f"{event.last_policy_kind}); another reader of the topic takes it"
            )

        def liveliness(info: QoSLivelinessChangedInfo) -> None:
            if reader.source is not None:
                self._sources.liveliness(reader.source, info)

        if not (quiet_incompatible or watched):
            return None
        return SubscriptionEventCallbacks(
            incompatible_qos=incompatible if quiet_incompatible else None,
            liveliness=liveliness if watched else None,
        )

    def now_ns(self) -> int | None:
        """The node's time [ns]: its ROS clock (the wall clock + clock_offset_s, or /clock with
        use_sim_time), or with sample_clock the newest sample stamp it has accepted (None before
        the first: no stamp window yet)."""
        if self.sample_clock:
            return self._freshness.newest_ns
        if self._on_sim_time():
            return int(self.get_clock().now().nanoseconds)
        return self.wall_ns()

    def _on_sim_time(self) -> bool:
        clock = self.get_clock()
        return isinstance(clock, ROSClock) and clock.ros_time_is_active

    def wall_ns(self) -> int:
        """The node's wall clock [ns]: the system clock + clock_offset_s."""
        return time.time_ns() + self._clock_offset_ns

    def clocks_ns(self) -> tuple[int, int] | None:
        """(the node's clock, the steady wall clock) an input stamp is judged against [ns];
        None: no clock yet (sample_clock before the first sample). Off the wall clock (sample
        clock, sim time) both are the node's clock."""
        now = self.now_ns()
        if now is None:
            return None
        if self.sample_clock or self._on_sim_time():
            return now, now
        return now, self._steady_wall.now(time.monotonic_ns())

    def _judge(self, stamp_ns: int) -> tuple[Verdict, str]:
        clocks = self.clocks_ns()
        if clocks is None:
            return Verdict.FRESH, ""
        return self._freshness.judge(stamp_ns, *clocks)

    def new_timeline(self) -> None:
        """The samples' clock went back (a clock step, re-anchored): forget what orders inputs
        by stamp, as after a gap."""

    def deliver(self, topic: str, msg: Any) -> None:
        """Hand a message taken from the subscription by hand through the same checks."""
        self._through_checks(self._readers[topic], msg)

    def _reject(self, topic: str, reason: str) -> None:
        count = self._rejected.get(topic, 0) + 1
        self._rejected[topic] = count
        self._last_rejection = f"{topic}: {reason}"
        kind = re.sub(r"[-+.\d]+(e[-+]?\d+)?", "#", reason)  # the reason without its figures
        new = self._rejection_kinds.get(topic) != kind  # a new kind or a new episode
        self._rejection_kinds[topic] = kind
        if new or count <= 3 or count % 100 == 0:  # each new one, the first, every 100th
            self.log.warning(f"rejected input #{count} on {topic}: {reason}")

    def table_publications(self) -> list[tuple[Any, int]]:
        return publications(self.get_name(), self.params.values)

    def unmatched(self) -> list[str]:
        """What keeps the node from activation: a link short of peers, or a chain input whose
        one publisher is not identified yet (or not alone)."""
        short = [f"{name} {count()}/{need}" for name, count, need in self._links if count() < need]
        if not self._safe_from_strangers:
            return short
        return short + self._sources.unidentified()

    # --- lifecycle ----------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.configure()
        except ValueError as exc:
            self.log.error(f"configure failed: {exc}")
            self._destroy_endpoints()
            return FAILURE
        self.publish_diagnostics()
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        missing = self.unmatched()
        if missing:
            if missing != self._reported_unmatched:  # the manager retries: say it once
                self.log.warning("not activated yet, unmatched: " + "; ".join(missing))
                self._reported_unmatched = missing
            return FAILURE
        self._reported_unmatched = None
        self.active = True
        self.activate()
        self.publish_diagnostics()
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.deactivate()
        self.publish_diagnostics()
        return SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._destroy_endpoints()
        self.cleanup()
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.active:  # shutdown from active: the safe state first
            self.active = False
            self.deactivate()
        self.publish_diagnostics()
        return SUCCESS

    def _on_change_state(
        self, request: ChangeState.Request, response: ChangeState.Response
    ) -> ChangeState.Response:
        """Every ChangeState request, from anyone: one the state has not is refused and logged
        (rclpy would raise it into the executor and end the process); with lifecycle_from
        manager, one while a client other than the manager is there too."""
        asked = request.transition.label or str(request.transition.id)
        state = self.lifecycle_state()
        available = {
            t[0]: t[1]
            for t in self._state_machine.available_transitions
            if t[2] == self._state_id()
        }
        label = request.transition.label
        known = label in available.values() if label else request.transition.id in available
        if not known:
            self.lifecycle_refusals += 1
            others = self.lifecycle_clients(exclude_managers=True)
            self.log.warning(
                f"refused lifecycle transition {asked!r} in state {state}: it has only "
                f"{sorted(available.values())}"
                + (f" (other clients of change_state: {', '.join(others)})" if others else "")
            )
            response.success = False
            return response
        if self.lifecycle_from == LifecycleFrom.MANAGER:
            others = self.lifecycle_clients(exclude_managers=True)
            managers = len(self.lifecycle_clients()) - len(others)
            if others or managers != 1:
                self.lifecycle_refusals += 1
                why = (
                    f"other clients of change_state: {', '.join(others)}"
                    if others
                    else f"{managers} clients of the graph's manager (need exactly 1)"
                )
                self.log.error(
                    f"refused lifecycle transition {asked!r} (lifecycle_from manager): {why}; "
                    "only the graph's manager may change this node's state"
                )
                response.success = False
                return response
        try:
            result: ChangeState.Response = self._lifecycle_request(request, response)
        except RuntimeError as exc:  # rcl's RCLError: the state machine refused it
            self.lifecycle_refusals += 1
            self.log.warning(f"refused lifecycle transition {asked!r} in state {state}: {exc}")
            response.success = False
            return response
        return result

    def _state_id(self) -> int:
        return int(self._state_machine.current_state[0])

    def lifecycle_clients(self, exclude_managers: bool = False) -> list[str]:
        """The clients of this node's change_state service ("ns/node (GID ...)"), from the
        graph (who may request a transition; the request itself names none)."""
        topic = f"rq{self.get_fully_qualified_name()}/change_stateRequest"
        ns = self.get_namespace()
        found = []
        for info in self.get_publishers_info_by_topic(topic, no_mangle=True):
            manager = info.node_name in MANAGERS and info.node_namespace == ns
            if exclude_managers and manager:
                continue
            gid = bytes(info.endpoint_gid)
            found.append(endpoint_name(info.node_namespace, info.node_name, gid) + ")")
        return found

    def _guard_node_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """ROS's built-in parameters that would break a running node, and the node's own;
        a refusal is logged (an operator sees it in the node's log, not only in the answer)."""
        result = self._node_parameter_problem(params)
        if not result.successful:
            self.log.warning(f"refused parameter change: {result.reason}")
        return result

    def _node_parameter_problem(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name == "use_sim_time" and p.value != self.get_parameter("use_sim_time").value:
                if self.active or self.sample_clock:
                    why = "while the node is active" if self.active else "with sample_clock"
                    return SetParametersResult(
                        successful=False,
                        reason=f"use_sim_time cannot change {why}: every input would be judged "
                        "against another clock (deactivate the node first)",
                    )
            if p.name == CLOCK_OFFSET:
                value = p.value
                if isinstance(value, bool) or not isinstance(value, int | float):
                    return SetParametersResult(
                        successful=False, reason=f"{CLOCK_OFFSET}: expected a number, got {value!r}"
                    )
                if not math.isfinite(value) or abs(value) > 86400.0:
                    return SetParametersResult(
                        successful=False,
                        reason=f"{CLOCK_OFFSET} must be within +-86400 s, got {value!r}",
                    )
        return SetParametersResult(successful=True)

    def _apply_node_parameters(self, params: list[Parameter]) -> None:
        for p in params:
            if p.name == CLOCK_OFFSET:
                offset = round(float(p.value) * 1e9)
                if offset != self._clock_offset_ns:
                    self.log.warning(
                        f"{CLOCK_OFFSET} = {p.value:g} s: this node's wall clock steps by "
                        f"{(offset - self._clock_offset_ns) * 1e-9:+.3f} s"
                    )
                self._clock_offset_ns = offset

    def _destroy_endpoints(self) -> None:
        for endpoint in self._endpoints:
            if isinstance(endpoint, Publisher):
                self.destroy_publisher(endpoint)
            else:
                self.destroy_subscription(endpoint)
        self._endpoints.clear()
        self._links.clear()
        self._sources.clear()
        self._readers.clear()
        self._recent_messages.clear()
        self._inputs.clear()

    def lifecycle_state(self) -> str:
        return str(self._state_machine.current_state[1])

    # --- hooks for the subclasses -------------------------------------------------------
    def configure(self) -> None:
        """Create endpoints (publisher / subscription); raise ValueError to refuse."""

    def activate(self) -> None:
        """Start working (every endpoint is matched)."""

    def deactivate(self) -> None:
        """Go to the safe state."""

    def cleanup(self) -> None:
        """Forget run state (endpoints are already destroyed)."""

    @property
    def settings(self) -> T:
        return self.params.settings

    def on_settings(self, settings: T) -> None:
        """Called after a run-time parameter change was validated and accepted."""

    def expect_input(self, *topics: str) -> None:
        for topic in topics:
            self._inputs.setdefault(topic, None)

    def mark_input(self, topic: str) -> None:
        self._inputs[topic] = time.monotonic()

    def health(self) -> tuple[int, str, dict[str, Any]]:
        """(level, message, key values) of the node's own function; staleness is added."""
        return OK, "ok", {}

    def status(self) -> tuple[int, str, dict[str, Any]]:
        """health() with what every node adds: lifecycle, links, input ages, rejected inputs,
        strangers (ERROR)."""
        level, message, values = self.health()
        state = self.lifecycle_state()
        values["lifecycle"] = state
        if state != "active":
            level = max(level, WARN)
            if not message.startswith(state):
                message = f"not active ({state}): {message}"
        if self.lifecycle_refusals:
            values["lifecycle_refusals"] = self.lifecycle_refusals
        unmatched = self.unmatched()
        if unmatched:
            values["unmatched"] = "; ".join(unmatched)
        now = time.monotonic()
        problems = []
        for topic, seen in self._inputs.items():
            age = None if seen is None else now - seen
            values[f"age_s[{topic}]"] = "never" if age is None else f"{age:.3f}"
            if self.active and age is not None and age > STALE_AFTER_S:
                problems.append(f"stale {topic} ({age:.1f} s)")
        for topic, count in self._rejected.items():
            values[f"rejected[{topic}]"] = count
        if self._rejected:
            total = sum(self._rejected.values())
            problems.append(f"{total} inputs rejected (last: {self._last_rejection})")
        for topic, source in self._sources.by_topic.items():
            if source.ignored:
                values[f"ignored_for_strangers[{topic}]"] = source.ignored
        values["stranger_events"] = self._sources.events
        strangers = self._sources.strangers()
        if problems and level == OK:
            level = WARN
        if strangers:
            level = ERROR
            problems.insert(0, "stranger on " + "; ".join(strangers))
        if problems:
            message = "; ".join([*problems, message])
        return level, message, values

    def publish_diagnostics(self) -> None:
        level, message, values = self.status()
        self._diag_pub.publish(
            diagnostics_msg(
                self, level, f"dp_hil/{self.get_name()}", message, values, self.now_ns()
            )
        )

    def drain(self, executor: Executor) -> None:
        """After a stop request, before finish(): take what is still queued (the recorder)."""

    def finish(self) -> None:
        """Last words before the node is destroyed (e.g. a summary in the log)."""


def _overridable(topic: str) -> QoSOverridingOptions | None:
    """The sensor path's QoS can be set per run (ROS's own qos_overrides.<topic>.publisher|
    subscription.reliability|durability parameters; `dp-hil run --sensor-qos best_effort`)."""
    if topic not in SENSOR_PATH:
        return None
    return QoSOverridingOptions([QoSPolicyKind.RELIABILITY, QoSPolicyKind.DURABILITY])
