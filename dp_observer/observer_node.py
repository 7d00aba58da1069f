"""Observer node: d_hat_k from state/twist and the thrust of each sample, matched by stamp.

For stamp k+1 it needs nu_k+1 and the thrust that acted over [t_k, t_k+1] (stamped k): from
the topic the topic table gives for its thrust_source (thrust/applied: eq 24, default;
thrust/allocated; control/wrench: eq 8). dt comes from the stamps. The sample-by-sample
update is `dp_observer.driver.track`, shared with the in-process loop and the bag re-estimate.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import TwistStamped, WrenchStamped

from dp_hil.ros.conversions import nu_from_twist, stamp_ns, tau_from_wrench, wrench_msg
from dp_hil.ros.node import OK, WARN, DpNode, run_node
from dp_hil.ros.topics import DISTURBANCE_ESTIMATE, TWIST, thrust_source_topic
from dp_observer.driver import ObserverTrack, retuned, track
from dp_observer.params import OBSERVER, ObserverSettings

# Samples kept while waiting for their partner message (a few seconds at 100 Hz).
_MAX_PENDING = 1000


class ObserverNode(DpNode[ObserverSettings]):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("observer", OBSERVER, **kwargs)
        self._cfg = self.settings.config
        self.cleanup()

    def configure(self) -> None:
        self._pub = self.publisher(DISTURBANCE_ESTIMATE)
        self.subscription(TWIST, self._on_twist)
        self.subscription(self._thrust_topic, self._on_thrust)
        self.expect_input(TWIST, self._thrust_topic)

    def cleanup(self) -> None:
        self._thrust_topic = thrust_source_topic(self.settings.thrust_source)
        self._twists: dict[int, np.ndarray] = {}
        self._thrusts: dict[int, np.ndarray] = {}
        self._track: ObserverTrack | None = None
        self._last_stamp: int | None = None
        self._held_thrust: np.ndarray | None = None
        self._missing_thrust = 0
        self._estimates = 0

    def _on_twist(self, msg: TwistStamped) -> None:
        self.mark_input(TWIST)
        stamp = stamp_ns(msg)
        if self.active and (self._last_stamp is None or stamp > self._last_stamp):
            self._twists[stamp] = nu_from_twist(msg)
            self._advance()

    def _on_thrust(self, msg: WrenchStamped) -> None:
        self.mark_input(self._thrust_topic)
        stamp = stamp_ns(msg)
        if self.active and (self._last_stamp is None or stamp >= self._last_stamp):
            self._thrusts[stamp] = tau_from_wrench(msg)
            self._advance()

    def _advance(self) -> None:
        """Estimate every twist sample whose predecessor's thrust is known, in stamp order."""
        while self._twists:
            stamp = min(self._twists)
            nu = self._twists[stamp]
            tau, dt = None, 0.0
            if self._last_stamp is not None and self._cfg is not None:
                tau = self._thrusts.pop(self._last_stamp, None)
                if tau is None:
                    if len(self._twists) < 3 or self._held_thrust is None:
                        return  # wait for the thrust of the previous sample
                    tau = self._held_thrust  # it never came: hold the previous one
                    self._missing_thrust += 1
                self._held_thrust = tau
                dt = (stamp - self._last_stamp) * 1e-9
            d_hat, self._track = track(self._cfg, self._track, nu, tau, dt)
            del self._twists[stamp]
            self._last_stamp = stamp
            self._estimates += 1
            self._pub.publish(wrench_msg(d_hat, stamp))
        self._drop_old()

    def _drop_old(self) -> None:
        if self._last_stamp is not None:
            for old in [s for s in self._thrusts if s < self._last_stamp]:
                del self._thrusts[old]
        for pending in (self._twists, self._thrusts):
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
        }
        if self._missing_thrust:
            return WARN, f"{self._missing_thrust} samples without thrust (held previous)", values
        return OK, "ok", values


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(ObserverNode, args))


if __name__ == "__main__":
    main()
