"""The simulated vessel as one pure step: saturate the command (eq 22), apply B (eq 4), integrate.
With thruster dynamics (a lag, a rate limit or an azimuth: dp_plant/thruster_dynamics.py) the
command is what the thrusters follow, sub-step by sub-step, and B is taken at their angles.

This is what a real vessel replaces in a HIL rig: thruster command in, measured state out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.frames import heading, mv
from dp_common.thrusters import CS2_THRUSTERS, Thruster, saturate, thrust_limits, thrust_matrix
from dp_common.validation import vector
from dp_common.vessel import VesselModel
from dp_plant.dynamics import rk4_step
from dp_plant.environment import Environment, Weather, current_load, parts_vector
from dp_plant.thruster_dynamics import (
    Actuators,
    ThrusterModel,
    dynamic,
    generalized_force,
    initial_actuators,
    settle,
)


@dataclass(frozen=True, eq=False)
class PlantConfig:
    """The true vessel: model, thrusters with their physical limits, the environment.

    environment: the disturbance model (`dp_plant.environment`); default: no disturbance.
    substeps: RK4 sub-steps per sample period.
    """

    model: VesselModel = field(default_factory=VesselModel)
    thrusters: tuple[Thruster, ...] = CS2_THRUSTERS
    environment: Environment = field(default_factory=Weather)
    substeps: int = 4
    failures: tuple[tuple[float, tuple[str, ...]], ...] = ()  # (at t [s], thrusters lost then)
    track: bool = False  # keep the thrusters' state even when they act at once (feedback)
    B: FloatArray = field(init=False, repr=False)
    limits: FloatArray = field(init=False, repr=False)
    actuators: ThrusterModel | None = field(init=False, repr=False)  # None: eq 22 at once

    def __post_init__(self) -> None:
        if not self.thrusters:
            raise ValueError("thrusters: at least one thruster is required")
        names = [t.name for t in self.thrusters]
        if len(set(names)) != len(names):
            raise ValueError(f"thrusters: names must be unique, got {names}")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f"substeps must be an integer >= 1, got {self.substeps!r}")
        object.__setattr__(self, "B", thrust_matrix(self.thrusters))
        object.__setattr__(self, "limits", thrust_limits(self.thrusters))
        tracked = self.track or dynamic(self.thrusters)
        model = ThrusterModel.of(self.thrusters) if tracked else None
        object.__setattr__(self, "actuators", model)
        for at, lost in self.failures:
            unknown = sorted(set(lost) - set(names))
            if unknown or not lost or not (math.isfinite(at) and at >= 0.0):
                raise ValueError(
                    f"failures: {at!r}: {list(lost)} must name thrusters of {names} at a time "
                    f">= 0 s" + (f" (unknown: {unknown})" if unknown else "")
                )

    def failed_at(self, t: float) -> FloatArray | None:
        """Which thrusters have failed by time t (the scheduled failures); None: none."""
        lost = {name for at, names in self.failures if at <= t + 1e-9 for name in names}
        if not lost:
            return None
        return np.array([name in lost for name in self.thruster_names])

    @property
    def thruster_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)

    @property
    def thruster_angles(self) -> FloatArray:
        """Each thruster's own angle [rad] (a fixed one's line, an azimuth's start), (n,)."""
        return np.array([float(t.angle or 0.0) for t in self.thrusters])


@dataclass(frozen=True, eq=False)
class PlantState:
    """eta [m, m, rad] in world_ned (the low-frequency position the hull integrates; the true
    position adds the wave-frequency motion: `true_pose`) and nu [m/s, m/s, rad/s] in
    base_link_frd, each (3,); environment: the environment model's own state; motion: the
    wave-frequency motion eta_w [m, m, rad] at the state's time (None without waves), computed
    once when the state is made."""

    eta: FloatArray
    nu: FloatArray
    environment: Any = None
    motion: FloatArray | None = None
    actuators: Actuators | None = None  # the thrusters' own state, with thruster dynamics


@dataclass(frozen=True, eq=False)
class PlantStep:
    """Result of one sample period: the next state and what the thrusters really did."""

    state: PlantState
    u_applied: FloatArray  # per-thruster force after saturation [N], shape (n,) (delivered at
    # the period's end, with thruster dynamics; their angles: state.actuators)
    tau_applied: FloatArray  # B u_applied, generalized force [N, N, N m], shape (3,) (the
    # sub-steps' mean, with thruster dynamics)
    d: FloatArray  # disturbance over the period incl. the current's D R^T v_c at its start, (3,)
    environment: FloatArray  # the truth topic's values over the period (PART_NAMES order)


def initial_state(
    cfg: PlantConfig, eta0: ArrayLike, nu0: ArrayLike = (0.0, 0.0, 0.0), seed: int = 0
) -> PlantState:
    eta = vector("initial eta", eta0, 3)
    env = cfg.environment.initial(seed)
    actuators = initial_actuators(cfg.thrusters) if cfg.actuators is not None else None
    return PlantState(
        eta,
        vector("initial nu", nu0, 3),
        env,
        cfg.environment.motion(env, 0.0, heading(eta)),
        actuators,
    )


def plant_step(
    cfg: PlantConfig,
    state: PlantState,
    u_command: ArrayLike,
    t: float,
    dt: float,
    angles: ArrayLike | None = None,
    failed: ArrayLike | None = None,
) -> PlantStep:
    """Apply the zero-order-held thruster command over [t, t + dt] and integrate eq (1)-(2).

    One vessel (u (n,), state vectors (3,)) or a batch of them (u (N, n), states (N, 3)).
    With thruster dynamics: angles, the azimuths' commanded angles (None: where they are).
    failed: thrusters lost now (a running plant's failed_thrusters), besides cfg.failures."""
    u = np.asarray(u_command, dtype=float)
    if u.shape[-1:] != cfg.limits.shape[-1:] or u.ndim > 2:
        raise ValueError(
            f"thruster command: expected {cfg.limits.size} forces {cfg.thruster_names}, "
            f"got shape {u.shape}"
        )
    finite = all(map(math.isfinite, u.tolist())) if u.ndim == 1 else np.all(np.isfinite(u))
    if not finite:
        raise ValueError(f"thruster command must be finite, got {u.tolist()}")
    sea, env = cfg.environment.step(state.environment, t, dt, state.eta, state.nu)
    actuators = state.actuators
    broken = _lost(cfg, t, failed)
    if cfg.actuators is None or actuators is None:  # eq 22 and B at once (the paper's)
        if broken is not None:  # a failed thruster gives nothing
            u = np.where(broken, 0.0, u)
        u_applied = saturate(u, cfg.limits)
        tau_applied = mv(cfg.B, u_applied)
        eta, nu = rk4_step(
            state.eta, state.nu, tau_applied, sea.force, cfg.model, dt, cfg.substeps, sea.current
        )
    else:
        aim = actuators.angle if angles is None else np.asarray(angles, dtype=float)
        lost = np.zeros(len(cfg.thrusters), dtype=bool) if broken is None else broken
        h, eta, nu, forces = dt / cfg.substeps, state.eta, state.nu, []
        for _ in range(cfg.substeps):
            actuators = settle(cfg.actuators, actuators, u, aim, lost, h)
            forces.append(generalized_force(cfg.thrusters, actuators))
            eta, nu = rk4_step(eta, nu, forces[-1], sea.force, cfg.model, h, 1, sea.current)
        u_applied, tau_applied = actuators.thrust, np.mean(forces, axis=0)
    d = sea.force
    parts = sea.parts
    if sea.current is not None:  # the lumped disturbance the observer is to estimate
        load = current_load(cfg.model.D, heading(state.eta), sea.current)
        d = d + load
        parts = {**parts, "current": np.concatenate([load, sea.current], axis=-1)}
    if state.motion is not None and "waves" in parts:
        waves = np.concatenate([parts["waves"][..., :4], state.motion], axis=-1)
        parts = {**parts, "waves": waves}
    motion = cfg.environment.motion(env, t + dt, heading(eta))
    return PlantStep(
        PlantState(eta, nu, env, motion, actuators),
        u_applied,
        tau_applied,
        d,
        parts_vector(parts),
    )


def _lost(cfg: PlantConfig, t: float, failed: ArrayLike | None) -> FloatArray | None:
    """The thrusters out over [t, t + dt]: the scheduled failures and `failed` (a running
    plant's failed_thrusters), None when every thruster works."""
    scheduled = cfg.failed_at(t)
    if failed is None:
        return scheduled
    given = np.asarray(failed, dtype=bool)
    return given if scheduled is None else np.asarray(given | scheduled)


def true_pose(state: PlantState) -> FloatArray:
    """The vessel's true position: the hull's low-frequency eta plus the wave-frequency motion,
    eta + eta_w (Fossen 2021 ch. 10.2)."""
    return state.eta if state.motion is None else np.asarray(state.eta + state.motion)
