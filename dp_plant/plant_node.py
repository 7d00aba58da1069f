"""Plant node: the simulated vessel and the HIL clock, a managed (lifecycle) node.

Publishes the sensor sample k (sensors/pose, sensors/twist with a velocity sensor, and /clock
in lockstep) and the truth (truth/pose incl. the wave-frequency motion, truth/twist) stamped
epoch + k * period, applies the thruster command for stamp k over [t_k, t_k+1] and publishes
what it applied (thrust/applied, B tau_p), the true disturbance and the environment's parts
(disturbance/truth, truth/environment), stamped k.
- activate: the loop starts (or resumes) with the sample in progress. The launcher or
  lifecycle_manager activates the plant last, once the control side is active. In realtime a
  resumed plant's stamps continue on the wall clock (moved on by the pause, however long), and
  whenever the wall clock and the sample schedule part by more than REANCHOR_S (a step of the
  clock, either way) the stamps are re-anchored to the wall clock: the control side's stamp
  window never sees a plant that lags or leads it.
- realtime: a steady-clock timer ticks every period; the command for k must arrive before tick
  k+1, else it is a deadline miss and the previous command is held (zero-order hold). The
  schedule starts when the command for the sample in progress arrives: that first round trip
  carries DDS matching and first-call costs and says nothing about the loop's timing. If it
  has not come after FIRST_COMMAND_WAIT_S (its sample lost on a best-effort sensor path), the
  schedule starts without it.
  A stall of the plant process (ticks the timer skipped) is caught up at the next tick: the
  missed periods are integrated with the watchdog's thrust, so the stamps stay on wall time.
  Watchdog: from the command_timeout_periods-th period in a row without a valid command the
  thrusters get command_timeout_action (default zero thrust) and /diagnostics says ERROR with
  the cause; the first valid command ends it (logged with the number of periods lost).
- lockstep: step k is integrated when the command for k arrives; a command missing for
  lockstep_timeout_s is reported (log + /diagnostics) and the plant keeps waiting.
- command_timing latest (realtime; a DP computer on its own clock, through the UDP command
  datagram): a period applies the latest valid command received before its tick, whatever its
  stamp; a period without one is a deadline miss as above (held, then the watchdog).
- one source per command path (dp_hil.ros.sources): the only publisher thrust/command may have is
  this namespace's allocator node (or, command_source commands_udp, the UDP command bridge).
  Any other (a stranger on the domain, a second endpoint) is an ERROR naming its node and
  endpoint GID; with stranger_action safe (default) every command is ignored while it is there
  (the watchdog's safe state), so none of its commands is applied.
- deactivate (safe state): the thrusters go to zero. The period in progress is completed with
  zero thrust (realtime: at its tick, so within one period; lockstep: at once), its
  thrust/applied says so, and the loop pauses until the next activation.
- after duration_s the plant deactivates itself: `ros2 lifecycle get` says inactive, and its
  diagnostics say finished.
- plausibility (dp_plant.plausibility): a vessel state that is not finite or beyond the
  plausible.* bounds ends the run: the plant stops integrating, applies zero thrust, logs FATAL,
  reports ERROR with `implausible` on /diagnostics and deactivates itself; the launcher fails the
  run with that reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.publisher import Publisher
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from dp_common.choices import Mode
from dp_common.params import period_ns
from dp_hil.ros.conversions import (
    angles_from_joint_state,
    joint_state_msg,
    named_values_msg,
    ns_to_time,
    odometry_msg,
    pose_msg,
    sensor_pose_msg,
    sensor_twist_msg,
    stamp_ns,
    thrust_from_joint_state,
    twist_msg,
    wrench_msg,
)
from dp_hil.ros.diagnostics import ERROR, OK, WARN
from dp_hil.ros.node import DpNode
from dp_hil.ros.process import run_node
from dp_hil.ros.topics import (
    CLOCK,
    DISTURBANCE_TRUTH,
    SENSOR_POSE,
    SENSOR_TWIST,
    THRUST_APPLIED,
    THRUST_COMMAND,
    THRUST_FEEDBACK,
    TRUTH_ENVIRONMENT,
    TRUTH_ODOMETRY,
    TRUTH_POSE,
    TRUTH_TWIST,
)
from dp_plant.environment import PART_NAMES
from dp_plant.params import FUTURE_S, PLANT, STALE_S, CommandTiming, PlantSettings, SensorFault
from dp_plant.plant import PlantConfig, PlantState, initial_state, plant_step, true_pose
from dp_plant.plausibility import implausible
from dp_plant.report import PlantReport
from dp_plant.sensors import measure
from dp_plant.supervision import (
    CommandWatchdog,
    LatencyStats,
    Schedule,
    SentSamples,
    drift_ns,
    on_centiseconds,
)

MAX_CATCH_UP_S = 10.0  # a longer stall of the plant moves its schedule instead
# realtime: how long the first sample waits for its command before the schedule starts anyway
FIRST_COMMAND_WAIT_S = 2.0
# realtime: the wall clock this far [s] from the sample schedule re-anchors the stamps to it
REANCHOR_S = 0.5


@dataclass
class Counts:
    """What happened in the run so far (the report's counters)."""

    deadline_misses: int = 0
    late_commands: int = 0
    bad_commands: int = 0
    lockstep_timeouts: int = 0
    saturated_steps: int = 0
    safe_state_steps: int = 0
    injected_sensor_faults: int = 0
    catch_ups: int = 0  # stalls of this process caught up with
    caught_up_periods: int = 0  # periods integrated at once for them
    clock_reanchors: int = 0


class PlantNode(DpNode[PlantSettings]):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", PLANT, **kwargs)
        self._reset_run()
        self.create_timer(0.1, self._supervise, clock=self.steady)

    def _reset_run(self) -> None:
        s = self.settings
        self._period_ns = period_ns(s.rate_hz)
        self._dt = self._period_ns * 1e-9
        self._last_k = round(s.duration_s * s.rate_hz) if s.duration_s > 0 else None
        self._lockstep = s.mode == Mode.LOCKSTEP
        self._cfg: PlantConfig = s.config
        self._state: PlantState = initial_state(self._cfg, s.eta0, s.nu0, s.seed)
        self._k = 0
        self._epoch_ns = 0
        self._sample_stamp = 0  # the stamp published for sample k (in progress)
        self._started = False
        self._finished = False
        self._final_answered = False  # the command for the last sample came (not integrated)
        self._implausible = ""  # why the vessel's state is not plausible ("": it is)
        self._stopping = False  # realtime deactivation: the tick in progress applies zero
        self._paused_at: float | None = None  # monotonic time of the last deactivation
        self._command: np.ndarray | None = None  # command for the current stamp, if arrived
        self._held = np.zeros(len(self._cfg.thrusters))
        self._angles: np.ndarray | None = None  # the azimuths' last commanded angles
        self._sent = SentSamples()
        self._missed_steps: list[int] = []
        self._schedule = Schedule(self._dt)
        self._watchdog = CommandWatchdog(s.command_timeout_periods, s.command_timeout_action)
        self._latency = LatencyStats(self._dt)
        self._counts = Counts()
        self._timeout_reported_k = -1
        self._tick_timer: Timer | None = None
        self._clock_pub: Publisher | None = None

    def table_publications(self) -> list[tuple[Any, int]]:
        """The table's readers of each plant topic, plus the recorder when asked to wait for it.
        The sensors always have one: the observer, or (its sensor_source sensor_input, which
        the plant cannot know) the NMEA output that carries them to the control side."""
        extra = int(self.settings.wait_for_recorder)
        return [
            (topic, (max(readers, 1) if topic.name == SENSOR_POSE else readers) + extra)
            for topic, readers in super().table_publications()
        ]

    # --- lifecycle ---------------------------------------------------------------------
    def configure(self) -> None:
        self._reset_run()
        self._sensor_pose_pub = self.publisher(SENSOR_POSE)
        self._sensor_twist_pub = (
            self.publisher(SENSOR_TWIST) if self.settings.sensors.velocity else None
        )
        self._pose_pub = self.publisher(TRUTH_POSE)
        self._twist_pub = self.publisher(TRUTH_TWIST)
        self._odometry_pub = self.publisher(TRUTH_ODOMETRY)
        self._applied_pub = self.publisher(THRUST_APPLIED)
        self._truth_pub = self.publisher(DISTURBANCE_TRUTH)
        self._environment_pub = self.publisher(TRUTH_ENVIRONMENT)
        self._feedback_pub = (
            self.publisher(THRUST_FEEDBACK) if self.settings.thrust_feedback else None
        )
        if self._lockstep:
            self._clock_pub = self.publisher(CLOCK)
        self._command_sub = self.subscription(
            THRUST_COMMAND, self._on_command, source=self.settings.command_source
        )
        self.expect_input(THRUST_COMMAND)

    def activate(self) -> None:
        if self._finished:
            return
        if not self._started:
            self._start()
            return
        paused = time.monotonic() - (self._paused_at or time.monotonic())
        self.log.info(f"resuming at step {self._k} after {paused:.3f} s inactive")
        if not self._lockstep:  # the next sample is stamped on the wall clock again
            self._reanchor("resumed")
        if self._command is not None:
            self._apply_command()

    def deactivate(self) -> None:
        self._command = None
        self._paused_at = time.monotonic()
        if self._finished or not self._started:
            return
        if self._tick_timer is not None and not self._lockstep:
            self._stopping = True  # the tick of this period applies zero thrust, then pauses
        else:
            self._safe_step()

    def cleanup(self) -> None:
        self._cancel_ticks()
        self._reset_run()

    # --- time ---------------------------------------------------------------------------
    def _start(self) -> None:
        self._started = True
        # Lockstep time starts at 0 (it is /clock); realtime stamps are wall time, on whole
        # centiseconds (a rate whose period is too, 100 or 50 Hz, keeps every stamp on them:
        # the resolution of NMEA 0183 time, from which the control side recovers the stamp)
        self._epoch_ns = 0 if self._lockstep else on_centiseconds(self.wall_ns())
        self.log.info(
            f"starting: {self.settings.mode}, {self.settings.rate_hz:g} Hz, "
            f"{'until stopped' if self._last_k is None else f'{self._last_k} steps'}"
        )
        self._publish_sensors()
        self._publish_truth()

    def _stamp(self, k: int) -> int:
        return self._epoch_ns + k * self._period_ns

    def now_ns(self) -> int | None:
        """With sample_clock the plant is the clock: the stamp of its sample in progress."""
        return self._sample_stamp if self.sample_clock else super().now_ns()

    def clocks_ns(self) -> tuple[int, int] | None:
        """The plant's inputs (its commands) answer its own samples: once started, they are
        judged against the sample in progress, whatever the wall clock does."""
        if self._started:
            return self._sample_stamp, self._sample_stamp
        return super().clocks_ns()

    def _reanchor(self, why: str, drift: int | None = None) -> None:
        """Stamps continue from the wall clock (realtime): sample k's formula gives the wall
        time now, so the next sample goes out stamped with the time it is sent."""
        drift = self.wall_ns() - self._stamp(self._k) if drift is None else drift
        drift = on_centiseconds(drift)
        if drift == 0:
            return
        self._epoch_ns += drift
        self._counts.clock_reanchors += 1
        self.log.warning(
            f"{why}: stamps continue on the wall clock from step {self._k} "
            f"({drift * 1e-9:+.3f} s against the sample schedule)"
        )

    # --- samples ------------------------------------------------------------------------
    def _publish_sensors(self) -> None:
        """Sample k: the thrusters' feedback and what the sensors give (the control side waits
        for them)."""
        stamp = self._stamp(self._k)
        self._sample_stamp = stamp
        self._command = None
        self._sent.add(stamp, time.monotonic())
        if self._feedback_pub is not None:
            self._feedback_pub.publish(self._feedback(stamp))
        eta = true_pose(self._state)
        m = measure(self.settings.sensors, self.settings.seed, self._k, eta, self._state.nu)
        pose = sensor_pose_msg(m.eta, m.eta_std, stamp)
        if self.settings.inject_sensor_fault != SensorFault.NONE:
            self._counts.injected_sensor_faults += 1
            inject_sensor_fault(pose, self.settings.inject_sensor_fault)
        self._sensor_pose_pub.publish(pose)
        if self._sensor_twist_pub is not None:
            self._sensor_twist_pub.publish(sensor_twist_msg(m.nu, m.nu_std, stamp))

    def _feedback(self, stamp: int) -> JointState:
        """thrust/feedback: each working thruster's delivered thrust and angle at t_k (with
        thrust_feedback the plant always keeps its thrusters' state: PlantConfig.track)."""
        a = self._state.actuators
        assert a is not None
        names = self._cfg.thruster_names
        working = [i for i in range(len(names)) if not a.failed[i]]
        return joint_state_msg(
            [names[i] for i in working], a.thrust[working], stamp, a.angle[working]
        )

    def _publish_truth(self) -> None:
        """Sample k for the recorder and the analysis (/clock, truth), after the sensors: the
        control side starts on them meanwhile."""
        stamp = self._sample_stamp
        if self._clock_pub is not None:
            self._clock_pub.publish(ClockMsg(clock=ns_to_time(stamp)))
        eta = true_pose(self._state)
        self._pose_pub.publish(pose_msg(eta, stamp))
        self._twist_pub.publish(twist_msg(self._state.nu, stamp))
        self._odometry_pub.publish(odometry_msg(eta, self._state.nu, stamp))

    # --- commands -----------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        self.mark_input(THRUST_COMMAND)
        stamp = stamp_ns(msg)
        if self._finished and not self._final_answered and stamp == self._sample_stamp:
            self._final_answered = True  # the chain has answered every sample: say so at once
            self.publish_diagnostics()
        if not self._started or self._finished:
            return
        try:
            u = thrust_from_joint_state(msg, self._cfg.thruster_names)
            angles = angles_from_joint_state(msg, self._cfg.thruster_names)
        except ValueError as exc:
            self._counts.bad_commands += 1
            self.log.warning(f"ignored thrust command: {exc}")
            return
        latest = self.settings.command_timing == CommandTiming.LATEST
        if stamp != self._sample_stamp and not latest:
            if not self._lockstep and stamp in self._sent:
                self._counts.late_commands += 1
                self._record_latency(stamp)
            return  # lockstep: a duplicate or stale sample from transient-local history
        if (self._command is not None and not latest) or self._stopping:
            return  # latest: a later command of the same period replaces the earlier
        self._command = u
        if angles is not None:
            self._angles = angles
        if self.active:
            self._record_latency(stamp)
            self._apply_command()
        # inactive: kept for the sample in progress, applied once the plant is activated (its
        # wait is the operator's, not the loop's: no latency figure)

    def _apply_command(self) -> None:
        assert self._command is not None
        if self._lockstep:
            self._advance(self._command)
        elif self._tick_timer is None:
            self._start_ticks()

    def _start_ticks(self) -> None:
        self._schedule.begin(time.monotonic(), self._k)
        self._tick_timer = self.create_timer(self._dt, self._tick, clock=self.steady)

    def _record_latency(self, stamp: int) -> None:
        latency = self._sent.answered(stamp, time.monotonic())
        if latency is not None:
            self._latency.add(latency)

    def _take_delivered_commands(self) -> None:
        """Commands DDS has delivered but the executor has not dispatched yet: rclpy runs ready
        timers before ready subscriptions, so after a stall of the process the tick would
        otherwise miss a command that arrived in time."""
        handle = self._command_sub.handle
        with handle:
            while self._command is None:
                taken = handle.take_message(JointState, False)
                if taken is None:
                    return
                self.deliver(THRUST_COMMAND, taken[0])

    # --- the realtime schedule ----------------------------------------------------------
    def _tick(self) -> None:
        if self._finished or self._implausible:
            return
        if self._stopping:
            self._safe_step()
            return
        now = time.monotonic()
        self._latency.lateness.append(self._schedule.late_ms(now, self._k))
        behind = self._schedule.behind(now, self._k)
        if self._command is None:
            self._take_delivered_commands()
        if self._command is None:
            self._counts.deadline_misses += 1
            if len(self._missed_steps) < 20:
                self._missed_steps.append(self._k)
            u = self._without_command()
        else:
            lost = self._watchdog.command_came()
            if lost:
                self.log.info(
                    f"watchdog: valid thrust commands are back at k={self._k} after "
                    f"{lost} periods without; resuming"
                )
            u = self._command
        self._advance(u, on_schedule=behind <= 0)
        if behind > 0:
            self._catch_up(behind)

    def _catch_up(self, periods: int) -> None:
        """The world does not wait for a stalled plant: integrate the periods whose ticks were
        missed, with the watchdog's thrust (no command could come for them), so that the
        stamps stay on the wall clock (the nodes' stamp window would reject a plant that
        lags). Beyond MAX_CATCH_UP_S the schedule is re-anchored instead (time jumps)."""
        self._counts.catch_ups += 1
        done = self._schedule.catch_up(periods, MAX_CATCH_UP_S)
        self.log.error(
            f"behind schedule by {periods} periods ({periods * self._dt:.3f} s, this process "
            f"stalled): {done} integrated at once with the watchdog's thrust"
            + (f", the schedule moved by the other {periods - done}" if periods > done else "")
        )
        for _ in range(done):
            if self._finished or self._implausible:
                return
            self._counts.deadline_misses += 1
            self._counts.caught_up_periods += 1
            self._advance(self._without_command())

    def _without_command(self) -> np.ndarray:
        """The thrust for a period without a valid command (the watchdog's), said when it fires."""
        u, fired = self._watchdog.missed(self._held)
        if fired:
            limit = self._watchdog.limit
            self.log.error(
                f"watchdog: no valid {THRUST_COMMAND} for {limit} periods (since k="
                f"{self._k - limit + 1}); thrusters: {self.settings.command_timeout_action}"
            )
        return u

    def _safe_step(self) -> None:
        """The period in progress with zero thrust, then pause (deactivated)."""
        self._cancel_ticks()
        self._stopping = False
        self._counts.safe_state_steps += 1
        self._advance(np.zeros(len(self._cfg.thrusters)))
        self.log.info(f"safe state: zero thrust applied over step {self._k - 1}")

    def _cancel_ticks(self) -> None:
        if self._tick_timer is not None:
            self._tick_timer.cancel()
            self.destroy_timer(self._tick_timer)
            self._tick_timer = None

    # --- one period ---------------------------------------------------------------------
    def _advance(self, u: np.ndarray, on_schedule: bool = False) -> None:
        """Integrate [t_k, t_k+1] with u, publish what was applied, then sample k+1.
        on_schedule (realtime, not catching up): the stamps follow the wall clock if it has
        stepped away from the schedule."""
        stamp = self._sample_stamp
        step = plant_step(
            self._cfg,
            self._state,
            u,
            self._k * self._dt,
            self._dt,
            angles=self._angles,
            failed=self.settings.failed,
        )
        reason = implausible(self.settings.plausible, self.settings.eta0, step)
        if reason:
            self._stop_implausible(reason, stamp)
            return
        if np.any(step.u_applied != u):
            self._counts.saturated_steps += 1
        # first what the control side reads (the thrust over [t_k, t_k+1], sample k+1), then
        # what only the recorder reads
        self._applied_pub.publish(wrench_msg(step.tau_applied, stamp))
        self._held = step.u_applied
        self._state = step.state
        self._k += 1
        if on_schedule and not self._lockstep:
            drift = drift_ns(self.wall_ns(), self._stamp(self._k), REANCHOR_S)
            if drift:
                self._reanchor("the wall clock left the sample schedule (a clock step?)", drift)
        self._publish_sensors()
        self._truth_pub.publish(wrench_msg(step.d, stamp))
        self._environment_pub.publish(named_values_msg(PART_NAMES, step.environment, stamp))
        self._publish_truth()
        if self._last_k is not None and self._k >= self._last_k:
            self._finished = True
            self._cancel_ticks()
            self.log.info(f"finished: {self._k} steps, {self._summary()}")
            self.publish_diagnostics()  # the launcher follows the run on /diagnostics

    def _stop_implausible(self, reason: str, stamp: int) -> None:
        """The vessel left any plausible state: no further step; zero thrust; the run fails."""
        self._implausible = f"at t = {self._k * self._dt:.3f} s (k={self._k}): {reason}"
        self._cancel_ticks()
        self._held = np.zeros(len(self._cfg.thrusters))
        self._applied_pub.publish(wrench_msg(self._cfg.B @ self._held, stamp))
        self.log.fatal(
            f"the vessel left any plausible state {self._implausible}; the plant stops "
            "(zero thrust) and the run fails"
        )
        self._finished = True
        self.publish_diagnostics()

    def _supervise(self) -> None:
        """Deactivate once finished; report a lockstep command that does not come; in realtime,
        start the schedule without the first command if it does not come (the sample it
        answers may have been lost on a best-effort sensor path: the world does not wait)."""
        if self._finished and self.active:
            self.trigger_deactivate()  # type: ignore[no-untyped-call]
            return
        if not self._started or not self.active or self._command is not None:
            return
        sent = self._sent.when(self._sample_stamp)
        waited = time.monotonic() - (sent if sent is not None else time.monotonic())
        if not self._lockstep:
            if self._tick_timer is None and not self._stopping and waited > FIRST_COMMAND_WAIT_S:
                self.log.warning(
                    f"no {THRUST_COMMAND} for the first sample k={self._k} after "
                    f"{FIRST_COMMAND_WAIT_S:g} s (lost on the way?): the schedule starts "
                    "without it"
                )
                self._start_ticks()
            return
        if waited > self.settings.lockstep_timeout_s and self._timeout_reported_k != self._k:
            self._counts.lockstep_timeouts += 1
            self._timeout_reported_k = self._k
            self.log.error(
                f"lockstep: no {THRUST_COMMAND} for stamp k={self._k} "
                f"(t={self._k * self._dt:.3f} s) after {waited:.1f} s; still waiting. "
                "Is the control side (observer, controller, allocator) running?"
            )

    def on_settings(self, settings: PlantSettings) -> None:
        self._cfg = settings.config  # only the disturbance is tunable
        if settings.failed is not None:
            names = [n for n, f in zip(self._cfg.thruster_names, settings.failed, strict=True) if f]
            self.log.warning(f"failed_thrusters: {', '.join(names)} stopped (zero thrust)")

    # --- reporting ----------------------------------------------------------------------
    def _summary(self) -> str:
        c, w = self._counts, self._watchdog
        lat = ", ".join(f"{k} {v:.2f}" for k, v in self._latency.figures().items())
        return (
            f"deadline misses {c.deadline_misses}, late {c.late_commands}, "
            f"lockstep timeouts {c.lockstep_timeouts}, watchdog events {w.events} "
            f"({w.steps} steps), saturated steps {c.saturated_steps}, {lat}, commands late "
            f"{self._latency.late} / too late {self._latency.too_late} of {self._latency.count}"
            + (f", missed steps {self._missed_steps}" if self._missed_steps else "")
        )

    def report(self) -> PlantReport:
        c = self._counts
        return PlantReport(
            mode=str(self.settings.mode),
            step=self._k,
            sim_time_s=round(self._k * self._dt, 3),
            deadline_misses=c.deadline_misses,
            late_commands=c.late_commands,
            bad_commands=c.bad_commands,
            lockstep_timeouts=c.lockstep_timeouts,
            saturated_steps=c.saturated_steps,
            safe_state_steps=c.safe_state_steps,
            watchdog_events=self._watchdog.events,
            watchdog_steps=self._watchdog.steps,
            injected_sensor_faults=c.injected_sensor_faults,
            catch_ups=c.catch_ups,
            caught_up_periods=c.caught_up_periods,
            clock_reanchors=c.clock_reanchors,
            inject_sensor_fault=str(self.settings.inject_sensor_fault),
            samples=self._latency.count,
            late_latencies=self._latency.late,
            too_late_latencies=self._latency.too_late,
            last_sample_answered=self._final_answered,
            finished=self._finished,
            implausible=self._implausible,
            pose=tuple(float(v) for v in true_pose(self._state)),  # type: ignore[arg-type]
            latency_ms=self._latency.figures(),
        )

    def health(self) -> tuple[int, str, dict[str, Any]]:
        values = self.report().to_values()
        c = self._counts
        if self._implausible:
            return ERROR, f"implausible vessel state {self._implausible}", values
        if c.lockstep_timeouts and self._timeout_reported_k == self._k:
            return ERROR, f"lockstep: waiting for command k={self._k}", values
        if self.active and self._watchdog.tripped:
            return (
                ERROR,
                f"watchdog: no valid thrust command for {self._watchdog.missing} periods; "
                f"thrusters: {self.settings.command_timeout_action}",
                values,
            )
        if c.deadline_misses or c.late_commands:
            return WARN, f"{c.deadline_misses} deadline misses", values
        if self._finished:
            return OK, "finished", values
        if self._started and not self.active:
            return OK, "inactive: thrusters at zero", values
        return OK, "running" if self.active else "waiting for activation", values

    def finish(self) -> None:
        self.log.info(f"stopping at step {self._k}: {self._summary()}")


def inject_sensor_fault(msg: PoseWithCovarianceStamped, fault: str) -> None:
    """Turn a sensors/pose sample into what a failing position reference sends."""
    if fault == SensorFault.NAN:
        msg.pose.pose.position.x = math.nan
    elif fault == SensorFault.ABSURD:
        msg.pose.pose.position.x = 1e12
    elif fault == SensorFault.ZERO_QUATERNION:
        q = msg.pose.pose.orientation
        q.x = q.y = q.z = q.w = 0.0
    elif fault in (SensorFault.STALE_STAMP, SensorFault.FUTURE_STAMP):
        offset = -STALE_S if fault == SensorFault.STALE_STAMP else FUTURE_S
        msg.header.stamp = ns_to_time(max(0, stamp_ns(msg) + round(offset * 1e9)))


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(PlantNode, args))


if __name__ == "__main__":
    main()
