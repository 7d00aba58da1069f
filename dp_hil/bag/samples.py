"""Raw CDR samples of the chain topics -> a Trajectory, matched by stamp (live run or bag)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from dp_common.arrays import FloatArray
from dp_hil.ros.conversions import (
    eta_from_pose,
    nu_from_twist,
    stamp_ns,
    tau_from_wrench,
    thrust_from_joint_state,
)
from dp_hil.ros.topics import (
    CONTROL_WRENCH,
    DISTURBANCE_ESTIMATE,
    DISTURBANCE_TRUTH,
    POSE,
    THRUST_APPLIED,
    THRUST_COMMAND,
    TRUTH_ENVIRONMENT,
    TRUTH_POSE,
    TRUTH_TWIST,
    TWIST,
)
from dp_hil.sim.trajectory import Trajectory
from dp_plant.environment import PART_NAMES


def trajectory_from_samples(
    raw: Mapping[str, Sequence[bytes]],
    thruster_names: tuple[str, ...],
    B: FloatArray,
    skipped: dict[str, int] | None = None,
) -> Trajectory:
    """Assemble the run's Trajectory from the recorded raw CDR samples, matched by stamp.

    The truth comes from truth/pose and truth/twist; a bag recorded before the sensors existed
    has only state/pose and state/twist, which were the truth then (the estimate is set to it).
    A record that does not decode or convert (a malformed message, a non-finite command) is
    skipped and counted in `skipped` (topic -> count): its sample is missing (NaN), the rest
    of the run is analysed. Of two records with one stamp the first counts, as for the plant.
    """
    invalid = skipped if skipped is not None else {}

    def _by_stamp(
        topic: str, samples: Sequence[bytes], msg_type: type, convert: Callable[[Any], Any]
    ) -> dict[int, np.ndarray]:
        out: dict[int, np.ndarray] = {}
        for data in samples:
            try:
                msg = deserialize_message(data, msg_type)
                value = convert(msg)
            except Exception:
                invalid[topic] = invalid.get(topic, 0) + 1
                continue
            out.setdefault(stamp_ns(msg), value)
        return out

    names = thruster_names
    truth_topics = (TRUTH_POSE, TRUTH_TWIST) if raw.get(TRUTH_POSE) else (POSE, TWIST)
    poses = _by_stamp(truth_topics[0], raw[truth_topics[0]], PoseStamped, eta_from_pose)
    stamps = sorted(poses)
    if not stamps:
        raise ValueError(f"no {truth_topics[0]} samples: nothing to analyse")
    twists = _by_stamp(truth_topics[1], raw[truth_topics[1]], TwistStamped, nu_from_twist)
    pose_hats = _by_stamp(POSE, raw.get(POSE, []), PoseStamped, eta_from_pose)
    twist_hats = _by_stamp(TWIST, raw.get(TWIST, []), TwistStamped, nu_from_twist)
    parts = _by_stamp(
        TRUTH_ENVIRONMENT,
        raw.get(TRUTH_ENVIRONMENT, []),
        JointState,
        lambda m: np.array(
            [dict(zip(m.name, m.position, strict=True)).get(n, np.nan) for n in PART_NAMES]
        ),
    )
    nan_parts = np.full(len(PART_NAMES), np.nan)
    estimates = _by_stamp(
        DISTURBANCE_ESTIMATE, raw[DISTURBANCE_ESTIMATE], WrenchStamped, tau_from_wrench
    )
    wrenches = _by_stamp(CONTROL_WRENCH, raw[CONTROL_WRENCH], WrenchStamped, tau_from_wrench)
    commands = _by_stamp(
        THRUST_COMMAND, raw[THRUST_COMMAND], JointState, lambda m: thrust_from_joint_state(m, names)
    )
    applied = _by_stamp(THRUST_APPLIED, raw[THRUST_APPLIED], WrenchStamped, tau_from_wrench)
    truth = _by_stamp(DISTURBANCE_TRUTH, raw[DISTURBANCE_TRUTH], WrenchStamped, tau_from_wrench)
    nan3 = np.full(3, np.nan)
    steps = stamps[:-1]
    eta = np.array([poses[s] for s in stamps])
    eta[:, 2] = np.unwrap(eta[:, 2])
    eta_hat = np.array([pose_hats.get(s, nan3) for s in stamps])
    eta_hat[:, 2] = np.unwrap(eta_hat[:, 2])
    tau_applied = np.array([applied.get(s, nan3) for s in steps]).reshape(-1, 3)
    # thrust/applied carries B u_applied; per-thruster forces come back through pinv(B): exact
    # for a square B (CS2), only the minimum-norm split for more thrusters than DOF
    b_pinv = np.linalg.pinv(B)
    return Trajectory(
        t=(np.array(stamps) - stamps[0]) * 1e-9,
        eta=eta,
        nu=np.array([twists.get(s, nan3) for s in stamps]),
        d_hat=np.array([estimates.get(s, nan3) for s in stamps]),
        tau_cmd=np.array([wrenches.get(s, nan3) for s in steps]).reshape(-1, 3),
        u_cmd=np.array([commands.get(s, np.full(len(names), np.nan)) for s in steps]).reshape(
            -1, len(names)
        ),
        u_applied=(tau_applied @ b_pinv.T).reshape(-1, len(names)),
        tau_applied=tau_applied,
        d_true=np.array([truth.get(s, nan3) for s in steps]).reshape(-1, 3),
        thruster_names=names,
        eta_hat=eta_hat,
        nu_hat=np.array([twist_hats.get(s, nan3) for s in stamps]),
        environment=np.array([parts.get(s, nan_parts) for s in steps]).reshape(-1, len(PART_NAMES)),
    )
