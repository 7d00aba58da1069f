"""Controller node: eq (12)-(15)/(27) for each stamp whose pose, twist and d_hat have arrived.

Publishes control/wrench (the generalized force demand) with the stamp of its inputs. The
setpoint comes from the `setpoint` topic (two readers: transient-local and volatile) or, until
one arrives, from the initial_setpoint parameter (NaN: hold the first measured pose). Every
setpoint it acts on goes out on control/setpoint (latched), stamped with the first sample it is
used for: the bag keeps what the controller did, whoever sent it and however briefly. Inputs
further apart than max_gap_periods sample periods (the period: the shortest step seen) are a
gap: logged, counted on /diagnostics, and the controller restarts its fuzzy weights and
reference model (`controller.restarted`) instead of adapting over the gap.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped

from dp_common.gaps import GapDetector
from dp_control.controller import ControllerState, adaptive_peak, controller_step, restarted
from dp_control.params import CONTROLLER, ControllerSettings
from dp_hil.ros.conversions import (
    WORLD_FRAME,
    eta_from_pose,
    nu_from_twist,
    pose_msg,
    stamp_ns,
    tau_from_wrench,
    wrench_msg,
)
from dp_hil.ros.diagnostics import OK, WARN
from dp_hil.ros.node import DpNode
from dp_hil.ros.process import run_node
from dp_hil.ros.qos import SETPOINT_LIVE_QOS
from dp_hil.ros.topics import (
    CONTROL_SETPOINT,
    CONTROL_WRENCH,
    DISTURBANCE_ESTIMATE,
    POSE,
    SETPOINT,
    TWIST,
)

_MAX_PENDING = 1000


class ControllerNode(DpNode[ControllerSettings]):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", CONTROLLER, **kwargs)
        self.cleanup()

    def configure(self) -> None:
        self._pub = self.publisher(CONTROL_WRENCH)
        self._setpoint_pub = self.publisher(CONTROL_SETPOINT)
        self.subscription(POSE, self._input(POSE, eta_from_pose))
        self.subscription(TWIST, self._input(TWIST, nu_from_twist))
        self.subscription(DISTURBANCE_ESTIMATE, self._input(DISTURBANCE_ESTIMATE, tau_from_wrench))
        # The operator's setpoint may come at any time, or never (initial_setpoint). Two
        # readers: the transient-local one gets the setpoint a latched publisher keeps (the
        # launcher's, also after a respawn); the volatile one matches any publisher, e.g. a
        # default `ros2 topic pub`. A message both deliver is taken once (`once`).
        for live in (False, True):
            self.subscription(
                SETPOINT,
                self._on_setpoint,
                writers=0,
                stamp_window=False,
                qos=SETPOINT_LIVE_QOS if live else None,
                quiet_incompatible=not live,
                once=True,
            )
        self.expect_input(POSE, TWIST, DISTURBANCE_ESTIMATE)

    def cleanup(self) -> None:
        self._eta_d = self.settings.initial_setpoint
        self._inputs_by_topic: dict[str, dict[int, np.ndarray]] = {
            POSE: {},
            TWIST: {},
            DISTURBANCE_ESTIMATE: {},
        }
        self._last_stamp = -1
        self._state = ControllerState()
        self._omega_peak = 0.0
        self._eps_peak = 0.0
        self._computed = 0
        self._compute_ms: deque[float] = deque(maxlen=1000)
        self._rejected_setpoints = 0
        self._last_eta: np.ndarray | None = None  # the pose of the last computed sample
        self._echoed: np.ndarray | None = None  # the setpoint last sent on control/setpoint
        self._gap = GapDetector(self.settings.max_gap_periods)  # period: the shortest step
        self._gaps = 0
        self._last_gap_s = 0.0

    def _input(self, topic: str, convert: Any) -> Any:
        def callback(msg: Any) -> None:
            self.mark_input(topic)
            stamp = stamp_ns(msg)
            if self.active and stamp > self._last_stamp:
                self._inputs_by_topic[topic][stamp] = convert(msg)
                self._compute(stamp)

        return callback

    def _on_setpoint(self, msg: PoseStamped) -> None:
        if msg.header.frame_id not in ("", WORLD_FRAME):
            self._rejected_setpoints += 1
            self.log.error(
                f"setpoint ignored: frame_id {msg.header.frame_id!r}, expected {WORLD_FRAME!r}"
            )
            return
        eta_d = eta_from_pose(msg)
        reference = self._last_eta if self._last_eta is not None else self._eta_d
        limit = self.settings.setpoint_max_step_m
        if reference is not None and np.hypot(*(eta_d[:2] - reference[:2])) > limit:
            self._rejected_setpoints += 1
            distance = float(np.hypot(*(eta_d[:2] - reference[:2])))
            self.log.error(
                f"setpoint ignored: {np.round(eta_d, 4).tolist()} is {distance:.3g} m from the "
                f"vessel, more than setpoint_max_step_m {limit:g} m"
            )
            return
        self._eta_d = eta_d
        self.log.info(f"setpoint eta_d = {np.round(self._eta_d, 4).tolist()}")

    def _compute(self, stamp: int) -> None:
        inputs = self._inputs_by_topic
        if not all(stamp in samples for samples in inputs.values()):
            self._drop_excess()
            return
        started = time.perf_counter()
        eta, nu, d_hat = (inputs[t].pop(stamp) for t in (POSE, TWIST, DISTURBANCE_ESTIMATE))
        self._last_eta = eta
        if self._eta_d is None:
            self._eta_d = eta.copy()
            self.log.info(f"no setpoint yet: holding {np.round(eta, 4).tolist()}")
        self._check_gap(stamp)
        if self._echoed is None or not np.array_equal(self._echoed, self._eta_d):
            self._echoed = np.array(self._eta_d, dtype=float)
            self._setpoint_pub.publish(pose_msg(self._echoed, stamp))
        out, self._state = controller_step(
            self.settings.config, self._state, stamp * 1e-9, eta, nu, d_hat, self._eta_d
        )
        omega, eps = adaptive_peak(self._state)
        self._omega_peak, self._eps_peak = max(self._omega_peak, omega), max(self._eps_peak, eps)
        self._pub.publish(wrench_msg(out.tau, stamp))
        self._compute_ms.append((time.perf_counter() - started) * 1e3)
        self._computed += 1
        self._last_stamp = stamp
        for samples in inputs.values():
            for old in [s for s in samples if s <= stamp]:
                del samples[old]

    def _check_gap(self, stamp: int) -> None:
        if self._last_stamp < 0:
            return
        step = stamp - self._last_stamp
        if self._gap.is_gap(self._last_stamp, stamp):
            self._gaps += 1
            self._last_gap_s = step * 1e-9
            self._state = restarted(self._state)
            self.log.warning(
                f"input gap of {step * 1e-9:.3f} s ({self._gap.periods(step):.0f} periods) "
                f"before t={stamp * 1e-9:.3f} s: fuzzy weights and reference model restarted"
            )
            return
        self._gap.learn(step)

    def new_timeline(self) -> None:
        """The samples' clock went back: forget the inputs waiting on the old timeline and
        restart the adaptive states, as after a gap."""
        for samples in self._inputs_by_topic.values():
            samples.clear()
        self._last_stamp = -1
        self._state = restarted(self._state)
        self._gaps += 1

    def _drop_excess(self) -> None:
        for samples in self._inputs_by_topic.values():
            while len(samples) > _MAX_PENDING:
                del samples[min(samples)]

    def health(self) -> tuple[int, str, dict[str, Any]]:
        values: dict[str, Any] = {
            "computed": self._computed,
            "setpoint": "none" if self._eta_d is None else np.round(self._eta_d, 4).tolist(),
            "rejected_setpoints": self._rejected_setpoints,
            "input_gaps": self._gaps,
            "fuzzy": self.settings.config.fuzzy is not None,
            "reference_model": self.settings.config.reference is not None,
            "omega_hat_max_abs": f"{self._omega_peak:.6g}",
            "eps_hat_max_abs": f"{self._eps_peak:.6g}",
        }
        if self._compute_ms:
            recent = np.asarray(self._compute_ms)
            values["compute_p50_ms"] = f"{np.percentile(recent, 50):.3f}"
            values["compute_max_ms"] = f"{recent.max():.3f}"
        if self._rejected_setpoints:
            return WARN, f"{self._rejected_setpoints} setpoints rejected (frame, step)", values
        if self._gaps:
            return (
                WARN,
                f"{self._gaps} input gaps (last {self._last_gap_s:.3f} s), restarted",
                values,
            )
        return OK, "ok", values


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(ControllerNode, args))


if __name__ == "__main__":
    main()
