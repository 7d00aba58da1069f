"""Observer node: the control computer's navigation. Per stamp, from the sensor sample
(sensors/pose, and sensors/twist with a velocity sensor; with sensor_source sensor_input
input/pose, the sensor input node's samples from a vessel's equipment) and the thrust: the
state estimate eta_hat, nu_hat (state/pose, state/twist; `dp_observer.estimator`) and d_hat
from nu_hat (disturbance/estimate; the paper's observer), all with the sample's stamp.

For stamp k+1 it needs the sensor sample k+1 and the thrust that acted over [t_k, t_k+1]
(stamped k): from the topic the topic table gives for its thrust_source (thrust/applied: eq 24,
default; thrust/allocated; control/wrench: eq 8). dt comes from the stamps. The sample-by-sample
updates are `dp_observer.driver.navigate` and `track`, shared with the in-process loop.
Samples further apart than max_gap_periods / rate_hz are a gap: logged, counted on
/diagnostics, and both estimators restart at the next sample with a fix (the state estimate at
that fix, d_hat from its last value) instead of integrating over the gap.
A sensor sample that fails the input checks on its values (NaN, absurd, not a rotation) but is
stamped right is a sample without that measurement: the estimator predicts (dead reckoning;
passthrough holds the last value) and the loop goes on; counted as invalid_sensor_samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped, WrenchStamped

from dp_common.gaps import GapDetector
from dp_hil.ros.conversions import (
    eta_from_sensor_pose,
    nu_from_sensor_twist,
    pose_msg,
    stamp_ns,
    tau_from_wrench,
    twist_msg,
    wrench_msg,
)
from dp_hil.ros.diagnostics import OK, WARN
from dp_hil.ros.node import DpNode
from dp_hil.ros.process import run_node
from dp_hil.ros.topics import (
    DISTURBANCE_ESTIMATE,
    INPUT_POSE,
    POSE,
    SENSOR_POSE,
    SENSOR_TWIST,
    TWIST,
    thrust_source_topic,
)
from dp_observer.driver import NavigationTrack, ObserverTrack, navigate, retuned, track
from dp_observer.params import OBSERVER, ObserverSettings, SensorSource

# Samples kept while waiting for their partner message (a few seconds at 100 Hz).
_MAX_PENDING = 1000


class ObserverNode(DpNode[ObserverSettings]):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("observer", OBSERVER, **kwargs)
        self._cfg = self.settings.config
        self.cleanup()

    def configure(self) -> None:
        self._pub = self.publisher(DISTURBANCE_ESTIMATE)
        self._pose_pub = self.publisher(POSE)
        self._twist_pub = self.publisher(TWIST)
        pose = SENSOR_POSE if self.settings.sensor_source == SensorSource.PLANT else INPUT_POSE
        self.subscription(pose, self._on_sensor_pose, on_invalid=self._no_pose)
        self._pose_topic = pose
        inputs = [pose, self._thrust_topic]
        if self.settings.velocity:
            self.subscription(SENSOR_TWIST, self._on_sensor_twist, on_invalid=self._no_velocity)
            inputs.append(SENSOR_TWIST)
        self.subscription(self._thrust_topic, self._on_thrust)
        self.expect_input(*inputs)

    def cleanup(self) -> None:
        self._thrust_topic = thrust_source_topic(self.settings.thrust_source)
        s = self.settings
        self._gap = GapDetector(s.max_gap_periods, round(1e9 / s.rate_hz))  # the sample period
        self._poses: dict[int, np.ndarray | None] = {}  # None: a sample without a fix
        self._velocities: dict[int, np.ndarray | None] = {}
        self._thrusts: dict[int, np.ndarray] = {}
        self._track: ObserverTrack | None = None
        self._nav: NavigationTrack | None = None
        self._last_stamp: int | None = None
        self._held_thrust: np.ndarray | None = None
        self._missing_thrust = 0
        self._estimates = 0
        self._no_fix = 0
        self._period_mismatch: float | None = None
        self._gaps = 0
        self._last_gap_s = 0.0
        self._d_hat: np.ndarray | None = None  # the last estimate, kept across a gap
        self._invalid = 0  # sensor samples whose values failed the checks
        self._missing_velocity = 0  # sensor samples whose velocity never came

    def _fresh(self, stamp: int) -> bool:
        return self.active and (self._last_stamp is None or stamp > self._last_stamp)

    def _on_sensor_pose(self, msg: PoseWithCovarianceStamped) -> None:
        self.mark_input(self._pose_topic)
        stamp = stamp_ns(msg)
        if self._fresh(stamp):
            self._poses[stamp] = eta_from_sensor_pose(msg)
            self._advance()

    def _no_pose(self, msg: PoseWithCovarianceStamped) -> None:
        """A sensor sample whose values failed the checks: this sample has no fix."""
        self._without(self._poses, stamp_ns(msg))

    def _no_velocity(self, msg: TwistWithCovarianceStamped) -> None:
        self._without(self._velocities, stamp_ns(msg))

    def _without(self, samples: dict[int, np.ndarray | None], stamp: int) -> None:
        """The sample at stamp has no such measurement (None: the estimator predicts)."""
        if self._fresh(stamp):
            self._invalid += 1
            samples[stamp] = None
            self._advance()

    def _on_sensor_twist(self, msg: TwistWithCovarianceStamped) -> None:
        self.mark_input(SENSOR_TWIST)
        stamp = stamp_ns(msg)
        if self._fresh(stamp):
            self._velocities[stamp] = nu_from_sensor_twist(msg)
            self._advance()

    def _on_thrust(self, msg: WrenchStamped) -> None:
        self.mark_input(self._thrust_topic)
        stamp = stamp_ns(msg)
        if self.active and (self._last_stamp is None or stamp >= self._last_stamp):
            self._thrusts[stamp] = tau_from_wrench(msg)
            self._advance()

    def _advance(self) -> None:
        """Estimate every complete sensor sample whose predecessor's thrust is known, in stamp
        order."""
        estimator = self.settings.estimator
        velocity = self.settings.velocity
        while self._poses:
            stamp = min(self._poses)
            if velocity and stamp not in self._velocities:
                if len(self._poses) < 3:
                    return  # wait for the velocity measurement of this sample
                # it never came (refused, or lost): this sample has no velocity, the next ones
                # must not wait behind it for ever
                self._velocities[stamp] = None
                self._missing_velocity += 1
            y = self._poses[stamp]
            nu_m = self._velocities.get(stamp) if velocity else None
            tau, dt = None, 0.0
            needs_thrust = self._cfg is not None or estimator.kind != "passthrough"
            last = self._last_stamp
            gap = self._gap.is_gap(last, stamp)
            # the first estimate, and a restart after a gap, need a fix (and, passthrough, a
            # velocity): without, go on to the next sample that has them
            starts = last is None or gap
            if starts and (y is None or (estimator.kind == "passthrough" and nu_m is None)):
                del self._poses[stamp]
                self._velocities.pop(stamp, None)
                continue
            if gap:
                assert last is not None
                self._restart((stamp - last) * 1e-9, stamp)
            elif last is not None:
                if needs_thrust:
                    tau = self._thrusts.pop(last, None)
                    if tau is None:
                        if len(self._poses) < 3 or self._held_thrust is None:
                            return  # wait for the thrust of the previous sample
                        tau = self._held_thrust  # it never came: hold the previous one
                        self._missing_thrust += 1
                    self._held_thrust = tau
                dt = (stamp - last) * 1e-9
                self._check_period(dt)
            eta_hat, nu_hat, self._nav = navigate(estimator, self._nav, y, nu_m, tau, dt)
            d_hat, self._track = track(self._cfg, self._track, nu_hat, tau, dt, self._d_hat)
            self._d_hat = d_hat
            del self._poses[stamp]
            self._velocities.pop(stamp, None)
            self._last_stamp = stamp
            self._estimates += 1
            self._no_fix += y is None
            self._pose_pub.publish(pose_msg(eta_hat, stamp))
            self._twist_pub.publish(twist_msg(nu_hat, stamp))
            self._pub.publish(wrench_msg(d_hat, stamp))
        self._drop_old()

    def new_timeline(self) -> None:
        """The samples' clock went back: what waits is on the old timeline; the estimators
        restart at the next fix (d_hat kept), as after a gap."""
        self._poses.clear()
        self._velocities.clear()
        self._thrusts.clear()
        self._last_stamp = None
        self._nav, self._track = None, None
        self._gaps += 1

    def _restart(self, dt: float, stamp: int) -> None:
        self._gaps += 1
        self._last_gap_s = dt
        self._nav, self._track = None, None
        self.log.warning(
            f"input gap of {dt:.3f} s ({dt * self.settings.rate_hz:.0f} periods) before "
            f"t={stamp * 1e-9:.3f} s: estimators restarted at this fix, d_hat kept"
        )

    def _check_period(self, dt: float) -> None:
        """The sensor schedule is in plant samples: the stamps must come at rate_hz."""
        expected = 1.0 / self.settings.rate_hz
        if abs(dt - expected) > 1e-6 and self._period_mismatch is None:
            self._period_mismatch = dt
            self.log.error(
                f"samples come every {dt * 1e3:.3f} ms but rate_hz {self.settings.rate_hz:g} "
                f"says {expected * 1e3:.3f} ms: the sensor schedule and the observer are off"
            )

    def _drop_old(self) -> None:
        if self._last_stamp is not None:
            for pending in (self._thrusts, self._velocities):
                for old in [s for s in pending if s < self._last_stamp]:
                    del pending[old]
        for pending in (self._poses, self._velocities, self._thrusts):
            while len(pending) > _MAX_PENDING:
                del pending[min(pending)]

    def on_settings(self, settings: ObserverSettings) -> None:
        # A new K0 keeps the current estimate: re-seed q so that d_hat does not jump.
        old, new = self._cfg, settings.config
        if old is not None and new is not None and self._track is not None:
            self._track = retuned(old, new, self._track)
        self._cfg = new

    def health(self) -> tuple[int, str, dict[str, Any]]:
        values: dict[str, Any] = {
            "thrust_source": self._thrust_topic,
            "estimates": self._estimates,
            "missing_thrust_samples": self._missing_thrust,
            "enabled": self._cfg is not None,
            "estimator": self.settings.estimator.kind,
            "samples_without_fix": self._no_fix,
            "input_gaps": self._gaps,
            "invalid_sensor_samples": self._invalid,
            "missing_velocity_samples": self._missing_velocity,
        }
        if self._period_mismatch is not None:
            return WARN, f"stamps every {self._period_mismatch * 1e3:.3f} ms, not 1/rate_hz", values
        if self._gaps:
            return (
                WARN,
                f"{self._gaps} input gaps (last {self._last_gap_s:.3f} s), restarted",
                values,
            )
        if self._missing_thrust:
            return WARN, f"{self._missing_thrust} samples without thrust (held previous)", values
        return OK, "ok", values


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(ObserverNode, args))


if __name__ == "__main__":
    main()
