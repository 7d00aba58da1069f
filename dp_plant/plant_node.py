"""Plant node: the simulated vessel and the HIL clock.

Publishes the sensor sample k (state/pose, state/twist, and /clock in lockstep) stamped
epoch + k * period, applies the thruster command for stamp k over [t_k, t_k+1] and publishes
what it applied (thrust/applied, B tau_p) and the true disturbance, both stamped k.
- realtime: a steady-clock timer ticks every period; the command for k must arrive before tick
  k+1, else it is a deadline miss and the previous command is held (zero-order hold). The
  schedule starts when the command for sample 0 arrives: that first round trip carries DDS
  matching and first-call costs and says nothing about the loop's timing.
- lockstep: step k is integrated when the command for k arrives; a command missing for
  lockstep_timeout_s is reported (log + /diagnostics) and the plant keeps waiting.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from dp_hil.node_params import PLANT, PlantSettings
from dp_hil.ros.conversions import (
    ns_to_time,
    pose_msg,
    stamp_ns,
    thrust_from_joint_state,
    twist_msg,
    wrench_msg,
)
from dp_hil.ros.node import ERROR, OK, WARN, DpNode, run_node
from dp_hil.ros.qos import CLOCK_QOS, DIAGNOSTICS_QOS
from dp_hil.ros.topics import (
    CLOCK,
    DIAGNOSTICS,
    DISTURBANCE_TRUTH,
    POSE,
    THRUST_APPLIED,
    THRUST_COMMAND,
    TWIST,
)
from dp_hil.scenario.scenario import period_ns
from dp_plant.plant import PlantConfig, initial_state, plant_step

# Latency percentiles cover the last STATS_WINDOW samples (100 s at 100 Hz); max, whole run.
STATS_WINDOW = 10_000
# Nodes whose `connected` diagnostics the plant waits for before it starts the loop.
CONTROL_SIDE = ("observer", "controller", "allocator")


class PlantNode(DpNode[PlantSettings]):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", PLANT, **kwargs)
        s = self.settings
        self._period_ns = period_ns(s.rate_hz)
        self._dt = self._period_ns * 1e-9
        self._last_k = round(s.duration_s * s.rate_hz) if s.duration_s > 0 else None
        self._lockstep = s.mode == "lockstep"
        self._state = initial_state(s.eta0, s.nu0)
        self._cfg: PlantConfig = s.config
        self._k = 0
        self._epoch_ns = 0
        self._started = False
        self._finished = False
        self._command: np.ndarray | None = None  # command for the current stamp, if arrived
        self._held = np.zeros(len(self._cfg.thrusters))
        self._published_at: dict[int, float] = {}  # k -> monotonic time sample k went out
        self._missed_steps: list[int] = []
        self._schedule_start = 0.0  # realtime: monotonic time of tick 0
        # timing figures over the last STATS_WINDOW samples (bounded: cheap in long runs)
        self._tick_late_ms: deque[float] = deque(maxlen=STATS_WINDOW)
        self._latencies_ms: deque[float] = deque(maxlen=STATS_WINDOW)
        self._latency_count = 0
        self._latency_max_ms = 0.0
        self._deadline_misses = 0
        self._late_commands = 0
        self._bad_commands = 0
        self._timeouts = 0
        self._timeout_reported_k = -1
        self._saturated_steps = 0

        # readers each output needs before the loop may start: the controller takes the pose,
        # observer and controller the twist, the observer the applied thrust.
        self._pose_pub = self.chain_publisher(PoseStamped, POSE, readers=1)
        self._twist_pub = self.chain_publisher(TwistStamped, TWIST, readers=2)
        self._applied_pub = self.chain_publisher(WrenchStamped, THRUST_APPLIED, readers=1)
        self._truth_pub = self.chain_publisher(WrenchStamped, DISTURBANCE_TRUTH, readers=0)
        self._clock_pub = (
            self.create_publisher(ClockMsg, CLOCK, CLOCK_QOS) if self._lockstep else None
        )
        self.chain_subscription(JointState, THRUST_COMMAND, self._on_command)
        self.expect_input(THRUST_COMMAND)
        self._peers: dict[str, bool] = dict.fromkeys(CONTROL_SIDE, False)
        self._ready = False
        self.create_subscription(
            DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, DIAGNOSTICS_QOS
        )
        self.create_service(Trigger, "~/start", self._on_start)
        self.create_timer(0.1, self._supervise, clock=self.steady)
        self._tick_timer = None

    # --- start -------------------------------------------------------------------------
    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        waiting = self.waiting_for()
        if self._started:
            response.success, response.message = False, "already started"
        elif waiting:
            response.success, response.message = False, "not ready: " + "; ".join(waiting)
        else:
            self._start()
            response.success, response.message = True, f"started in {self.settings.mode} mode"
        return response

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            peer = status.name.removeprefix("dp_hil/")
            if peer in self._peers and status.hardware_id == self.get_namespace():
                values = {kv.key: kv.value for kv in status.values}
                self._peers[peer] = values.get("connected") == "True"

    def waiting_for(self) -> list[str]:
        """What keeps the loop from starting: unmatched endpoints, unconnected peers."""
        return self.unmatched() + [f"{p} not connected" for p, ok in self._peers.items() if not ok]

    def _start(self) -> None:
        self._started = True
        # Lockstep time starts at 0 (it is /clock); realtime stamps are wall time.
        self._epoch_ns = 0 if self._lockstep else time.time_ns()
        self.get_logger().info(
            f"starting: {self.settings.mode}, {self.settings.rate_hz:g} Hz, "
            f"{'until stopped' if self._last_k is None else f'{self._last_k} steps'}"
        )
        self._publish_sample()

    # --- the loop ----------------------------------------------------------------------
    def _stamp(self, k: int) -> int:
        return self._epoch_ns + k * self._period_ns

    def _publish_sample(self) -> None:
        stamp = self._stamp(self._k)
        if self._clock_pub is not None:
            self._clock_pub.publish(ClockMsg(clock=ns_to_time(stamp)))
        self._command = None
        self._published_at[self._k] = time.monotonic()
        self._published_at.pop(self._k - 100, None)
        self._pose_pub.publish(pose_msg(self._state.eta, stamp))
        self._twist_pub.publish(twist_msg(self._state.nu, stamp))

    def _on_command(self, msg: JointState) -> None:
        self.mark_input(THRUST_COMMAND)
        if not self._started or self._finished:
            return
        try:
            u = thrust_from_joint_state(msg, self._cfg.thruster_names)
        except ValueError as exc:
            self._bad_commands += 1
            self.get_logger().warning(f"ignored thrust command: {exc}")
            return
        stamp = stamp_ns(msg)
        k = (stamp - self._epoch_ns) // self._period_ns
        if stamp != self._stamp(self._k):
            if k < self._k and not self._lockstep and k in self._published_at:
                self._late_commands += 1
                self._record_latency(k)
            return  # lockstep: a duplicate or stale sample from transient-local history
        if self._command is not None:
            return
        self._record_latency(k)
        self._command = u
        if self._lockstep:
            self._advance(u)
        elif self._tick_timer is None:
            self._schedule_start = time.monotonic()
            self._tick_timer = self.create_timer(self._dt, self._tick, clock=self.steady)

    def _record_latency(self, k: int) -> None:
        sent = self._published_at.pop(k, None)
        if sent is not None:
            latency = (time.monotonic() - sent) * 1e3
            self._latencies_ms.append(latency)
            self._latency_count += 1
            self._latency_max_ms = max(self._latency_max_ms, latency)

    def _tick(self) -> None:
        if self._finished:
            return
        # the tick that ends sample k is due at start + (k + 1) dt
        due = self._schedule_start + self._k * self._dt
        self._tick_late_ms.append((time.monotonic() - due - self._dt) * 1e3)
        if self._command is None:
            self._deadline_misses += 1
            if len(self._missed_steps) < 20:
                self._missed_steps.append(self._k)
            u = self._held
        else:
            u = self._command
        self._advance(u)

    def _advance(self, u: np.ndarray) -> None:
        """Integrate [t_k, t_k+1] with u, publish what was applied, then sample k+1."""
        stamp = self._stamp(self._k)
        step = plant_step(self._cfg, self._state, u, self._k * self._dt, self._dt)
        if np.any(step.u_applied != u):
            self._saturated_steps += 1
        self._applied_pub.publish(wrench_msg(step.tau_applied, stamp))
        self._truth_pub.publish(wrench_msg(step.d, stamp))
        self._held = step.u_applied
        self._state = step.state
        self._k += 1
        self._publish_sample()
        if self._last_k is not None and self._k >= self._last_k:
            self._finished = True
            if self._tick_timer is not None:
                self._tick_timer.cancel()
            self.get_logger().info(f"finished: {self._k} steps, {self._summary()}")

    def _supervise(self) -> None:
        """Autostart once connected; report a lockstep command that does not come."""
        if not self._started:
            ready = not self.waiting_for()
            if ready and self.settings.autostart:
                self._start()
            elif ready != self._ready:
                self.publish_diagnostics()  # tell the launcher at once
            self._ready = ready
            return
        waited = time.monotonic() - self._published_at.get(self._k, time.monotonic())
        if (
            self._lockstep
            and not self._finished
            and self._command is None
            and waited > self.settings.lockstep_timeout_s
            and self._timeout_reported_k != self._k
        ):
            self._timeouts += 1
            self._timeout_reported_k = self._k
            self.get_logger().error(
                f"lockstep: no {THRUST_COMMAND} for stamp k={self._k} "
                f"(t={self._k * self._dt:.3f} s) after {waited:.1f} s; still waiting. "
                "Is the control side (observer, controller, allocator) running?"
            )

    def on_settings(self, settings: PlantSettings) -> None:
        self._cfg = settings.config  # only the disturbance is tunable

    # --- reporting ---------------------------------------------------------------------
    def _latency_stats(self) -> dict[str, float]:
        if not self._latencies_ms:
            return {}
        lat = np.asarray(self._latencies_ms)
        stats = {
            "latency_p50_ms": float(np.percentile(lat, 50)),
            "latency_p99_ms": float(np.percentile(lat, 99)),
            "latency_max_ms": self._latency_max_ms,  # whole run
        }
        if self._tick_late_ms:
            late = np.asarray(self._tick_late_ms)
            stats["tick_late_p99_ms"] = float(np.percentile(late, 99))
            stats["tick_late_max_ms"] = float(late.max())
        return stats

    def _summary(self) -> str:
        stats = self._latency_stats()
        lat = ", ".join(f"{k} {v:.2f}" for k, v in stats.items())
        return (
            f"deadline misses {self._deadline_misses}, late {self._late_commands}, "
            f"lockstep timeouts {self._timeouts}, saturated steps {self._saturated_steps}, {lat}"
            + (f", missed steps {self._missed_steps}" if self._missed_steps else "")
        )

    def health(self) -> tuple[int, str, dict[str, Any]]:
        values: dict[str, Any] = {
            "mode": self.settings.mode,
            "step": self._k,
            "sim_time_s": f"{self._k * self._dt:.3f}",
            "started": self._started,
            "ready": not self.waiting_for(),
            "finished": self._finished,
            "deadline_misses": self._deadline_misses,
            "late_commands": self._late_commands,
            "bad_commands": self._bad_commands,
            "lockstep_timeouts": self._timeouts,
            "saturated_steps": self._saturated_steps,
            "samples": self._latency_count,
        }
        values.update({k: f"{v:.3f}" for k, v in self._latency_stats().items()})
        if self._timeouts and self._timeout_reported_k == self._k:
            return ERROR, f"lockstep: waiting for command k={self._k}", values
        if self._deadline_misses or self._late_commands:
            return WARN, f"{self._deadline_misses} deadline misses", values
        if not self._started:
            waiting = self.waiting_for()
            return OK, "waiting for " + "; ".join(waiting) if waiting else "ready", values
        return OK, "finished" if self._finished else "running", values

    def on_shutdown(self) -> None:
        self.get_logger().info(f"stopping at step {self._k}: {self._summary()}")


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(PlantNode, args))


if __name__ == "__main__":
    main()
