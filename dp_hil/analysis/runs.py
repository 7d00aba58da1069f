"""Analysis of recorded runs: bag -> trajectory, metrics, the paper's figures, report.md.

A bag is read by topic name and type (never by file position). The run's parameters come from
the bag's MCAP metadata record "dp_hil" (written by `dp-hil run`); a bag recorded any other way
is analysed with the CS2/paper defaults. The setpoint is the last one the controller acted on
(control/setpoint), else what its diagnostics or the `setpoint` topic say.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message

from dp_common.arrays import FloatArray
from dp_common.thrusters import Thruster
from dp_common.vessel import VesselModel
from dp_control.params import CONTROLLER
from dp_hil.bag.bagfile import BagContents, read_bag
from dp_hil.bag.samples import trajectory_from_samples
from dp_hil.ros.checks import problem
from dp_hil.ros.conversions import eta_from_pose
from dp_hil.ros.topics import CHAIN_TOPICS, CONTROL_SETPOINT, DIAGNOSTICS, POSE, SETPOINT
from dp_hil.sim.metrics import compute_metrics
from dp_hil.sim.trajectory import Trajectory
from dp_observer.driver import track
from dp_observer.observer import ObserverConfig
from dp_observer.params import OBSERVER
from dp_plant.environment import Weather
from dp_plant.params import PLANT


@dataclass
class RecordedRun:
    bag: Path
    name: str
    mode: str
    namespace: str
    params: dict[str, dict[str, Any]]
    trajectory: Trajectory
    eta_d: FloatArray
    counts: dict[str, int]
    complete: bool
    info: dict[str, Any] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)  # topic -> invalid records skipped

    @property
    def provenance(self) -> dict[str, Any] | None:
        """Where the run came from (dp_hil/provenance.py), None for a bag without one."""
        found = self.info.get("provenance")
        return found if isinstance(found, dict) else None

    @property
    def model(self) -> VesselModel:
        s = OBSERVER.settings(self.params.get("observer"))
        return s.config.model if s.config is not None else VesselModel()

    @property
    def thrusters(self) -> tuple[Thruster, ...]:
        """The vessel's thrusters with their physical limits (the plant's parameters)."""
        return tuple(PLANT.settings(self.params.get("plant")).config.thrusters)

    @property
    def environment(self) -> Weather:
        """The run's environment model (for the target wave spectrum)."""
        env = PLANT.settings(self.params.get("plant")).config.environment
        return env if isinstance(env, Weather) else Weather()

    def metrics(self) -> dict[str, Any]:
        return compute_metrics(self.trajectory, self.eta_d)


def _namespace(contents: BagContents, info: dict[str, Any]) -> str:
    if info.get("namespace"):
        return str(info["namespace"]).rstrip("/")
    poses = [t for t in contents.topics if t.endswith("/" + POSE)]
    if len(poses) != 1:
        raise ValueError(f"cannot tell the vessel namespace: topics ending in {POSE}: {poses}")
    return poses[0][: -len("/" + POSE)]


def _held_setpoint(contents: BagContents, ns: str) -> FloatArray | None:
    """The setpoint the controller held at the end, as its last /diagnostics report says: not
    every setpoint on the topic was accepted (NaN, too far: refused; anyone may publish)."""
    held = None
    for m in contents.messages:
        if m.topic != DIAGNOSTICS:
            continue
        for status in deserialize_message(m.data, DiagnosticArray).status:
            if status.name == "dp_hil/controller" and status.hardware_id == ns:
                value = {kv.key: kv.value for kv in status.values}.get("setpoint")
                parsed = yaml.safe_load(value) if value else None
                if isinstance(parsed, list) and len(parsed) == 3:
                    held = np.asarray(parsed, float)
    return held


def load_run(bag: Path) -> RecordedRun:
    """Read a bag directory (or .mcap file) recorded from a dp_hil graph."""
    contents = read_bag(bag)
    info = yaml.safe_load(contents.metadata.get("dp_hil", {}).get("run_info", "") or "") or {}
    ns = _namespace(contents, info)
    params: dict[str, dict[str, Any]] = info.get("parameters", {})
    plant = PLANT.settings(params.get("plant"))
    raw: dict[str, list[bytes]] = {}
    for m in contents.messages:
        if m.topic.startswith(ns + "/"):
            raw.setdefault(m.topic[len(ns) + 1 :], []).append(m.data)
    for topic in CHAIN_TOPICS:
        raw.setdefault(topic, [])
    if not raw.get(POSE):
        raise ValueError(f"{bag}: no {ns}/{POSE} messages: nothing to analyse")
    skipped: dict[str, int] = {}
    traj = trajectory_from_samples(
        raw, plant.config.thruster_names, plant.config.B, skipped, plant.config.thruster_angles
    )
    held = _held_setpoint(contents, ns)
    setpoints = [
        msg
        for msg in (deserialize_message(data, PoseStamped) for data in raw.get(SETPOINT, []))
        if problem(msg, 0, 0.0) is None
    ]
    taken = raw.get(CONTROL_SETPOINT, [])  # what the controller acted on, exactly
    if taken:
        eta_d = eta_from_pose(deserialize_message(taken[-1], PoseStamped))
    elif held is not None:
        eta_d = held
    elif setpoints:
        eta_d = eta_from_pose(setpoints[-1])
    else:
        sp = CONTROLLER.settings(params.get("controller")).initial_setpoint
        eta_d = sp if sp is not None else traj.eta[0]
    return RecordedRun(
        bag=bag,
        name=str(info.get("scenario", bag.name)),
        mode=str(info.get("mode", "unknown")),
        namespace=ns,
        params=params,
        trajectory=traj,
        eta_d=np.asarray(eta_d, float),
        counts={t: i.count for t, i in contents.topics.items()},
        complete=contents.complete,
        info=info,
        skipped=skipped,
    )


def reestimate(run: RecordedRun, K0: FloatArray) -> FloatArray:
    """d_hat the observer core would have produced with gain K0 on this run's nu and thrust.

    Uses the recorded state/twist (nu_hat, what the node's observer was fed; the true nu in a
    bag from before the estimator) and thrust/applied (eq 24), exactly as the node does.
    """
    cfg = ObserverConfig(np.asarray(K0, float), run.model, closed_loop_bound=False)
    traj = run.trajectory
    nu = traj.nu_hat if np.all(np.isfinite(traj.nu_hat)) else traj.nu
    out = np.zeros_like(nu)
    out[0], obs = track(cfg, None, nu[0])
    for k in range(len(traj.tau_applied)):
        dt = float(traj.t[k + 1] - traj.t[k])
        out[k + 1], obs = track(cfg, obs, nu[k + 1], traj.tau_applied[k], dt)
    return out


def estimate_metrics(t: FloatArray, d_hat: FloatArray, d_true: FloatArray) -> dict[str, Any]:
    """Final error and the time after which |d_hat - d| stays within 1 % of |d| (per run)."""
    n = min(len(d_hat), len(d_true))
    err = np.linalg.norm(d_hat[:n] - d_true[:n], axis=1)
    band = 0.01 * max(float(np.linalg.norm(d_true[n - 1])), 1e-9)
    outside = np.flatnonzero(err > band)
    settle = (
        None
        if outside.size and outside[-1] == n - 1
        else (float(t[outside[-1] + 1]) if outside.size else float(t[0]))
    )
    return {
        "dhat_final": [float(v) for v in d_hat[-1]],
        "abs_error_final": [float(v) for v in np.abs(d_hat[n - 1] - d_true[n - 1])],
        "settling_time_1pct_s": settle,
        "max_abs_error": float(err.max()) if n else math.nan,
    }
