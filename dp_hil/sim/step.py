"""One sample of the closed loop, for one vessel or a batch of them (the same code: every core
works on vectors (3,) or (N, 3)); the in-process loop (closed_loop.py) and the ensemble
(ensemble.py) both run it, so they cannot drift apart.

Per sample k, in the order the node graph does it:
  plant      the true pose (incl. wave-frequency motion) and the sensor sample of k
  observer   eta_hat_k, nu_hat_k from the sensor sample       (`driver.navigate`; ideal: the truth)
             d_hat_k from nu_hat_k and the thrust over [t_k-1, t_k] (eq 7-8 / 24, `driver.track`)
  controller tau_k = controller_step(eta_hat_k, nu_hat_k, d_hat_k, eta_d) (eq 12-15, 27)
  allocator  u_k = allocate(tau_k)                                (B^-1, limits)
             (any layout: thrust and angle per thruster from where they are, the feedback)
  plant      u_applied = sat(u_k), tau_applied = B u_applied       (eq 22, 4), integrate to k+1
The observer's thrust input is the applied B tau_p (eq 24), the allocated B u, or the commanded
tau_k (eq 8), by `observer_thrust`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dp_allocation.allocation import allocate
from dp_allocation.layout import LayoutConfig, allocate_from
from dp_common.arrays import FloatArray
from dp_common.frames import mv
from dp_control.controller import ControllerOutput, ControllerState, controller_step
from dp_observer.driver import NavigationTrack, ObserverTrack, navigate, track
from dp_plant.plant import PlantState, PlantStep, plant_step, true_pose
from dp_plant.plausibility import ImplausibleRun, Plausible, implausible
from dp_plant.sensors import measure


@dataclass(frozen=True, eq=False)
class Loop:
    """The cores' configurations of the loop (one vessel's, or a batch's stacked)."""

    plant: Any
    observer: Any
    allocator: Any
    controller: Any
    sensors: Any
    estimator: Any
    seed: Any  # an int, or the members' seeds (N,)
    eta_d: FloatArray
    eta0: FloatArray
    plausible: Plausible
    observer_thrust: str
    dt: float


@dataclass
class LoopState:
    """What the loop carries from one sample to the next."""

    plant: PlantState
    nav: NavigationTrack | None = None
    obs: ObserverTrack | None = None
    ctl: ControllerState = field(default_factory=ControllerState)
    thrust: FloatArray | None = None  # what the observer is fed for the last period


@dataclass(frozen=True, eq=False)
class Sample:
    """The state sample k and what the control side estimated from it."""

    eta: FloatArray
    nu: FloatArray
    eta_hat: FloatArray
    nu_hat: FloatArray
    d_hat: FloatArray


def observe(loop: Loop, s: LoopState, k: int) -> Sample:
    """The plant's sample k and the observer's estimates from it (advances s's observer)."""
    eta, nu = true_pose(s.plant), s.plant.nu
    m = measure(loop.sensors, loop.seed, k, eta, nu)
    eta_hat, nu_hat, s.nav = navigate(loop.estimator, s.nav, m.eta, m.nu, s.thrust, loop.dt, m.fix)
    d_hat, s.obs = track(loop.observer, s.obs, nu_hat, s.thrust, loop.dt)
    return Sample(eta, nu, eta_hat, nu_hat, d_hat)


def act(
    loop: Loop, s: LoopState, t: float, sample: Sample
) -> tuple[ControllerOutput, FloatArray, FloatArray, PlantStep]:
    """The controller's demand, the allocator's command (thrust and angle per thruster) and the
    plant's period over [t, t+dt] (advances s to sample k+1); ImplausibleRun when the vessel
    leaves every plausible state."""
    out, s.ctl = controller_step(
        loop.controller, s.ctl, t, sample.eta_hat, sample.nu_hat, sample.d_hat, loop.eta_d
    )
    if isinstance(loop.allocator, LayoutConfig):  # any layout: from the thrusters' feedback
        command = allocate_from(loop.allocator, out.tau, s.plant.actuators, loop.dt)
        u, angle, allocated = command.thrust, command.angle, command.tau_achieved
        step = plant_step(loop.plant, s.plant, u, t, loop.dt, angles=command.angle)
    else:
        u = allocate(loop.allocator, out.tau).u
        fixed = loop.plant.thruster_angles
        angle = fixed if np.shape(u) == np.shape(fixed) else np.broadcast_to(fixed, np.shape(u))
        allocated = None
        step = plant_step(loop.plant, s.plant, u, t, loop.dt)
    reason = implausible(loop.plausible, loop.eta0, step)
    if reason:  # as the plant node: the run fails, it has no result
        raise ImplausibleRun(f"the vessel left any plausible state at t = {t:.3f} s: {reason}")
    if loop.observer_thrust == "applied":
        s.thrust = step.tau_applied
    elif loop.observer_thrust == "allocated":
        s.thrust = mv(loop.allocator.B, u) if allocated is None else allocated
    else:
        s.thrust = out.tau
    s.plant = step.state
    return out, u, angle, step


def angles_applied(step: PlantStep, commanded: FloatArray) -> FloatArray:
    """Each thruster's angle at the end of the period (as thrust/feedback gives it): the
    commanded one without thruster dynamics, NaN for a failed thruster."""
    actuators = step.state.actuators
    if actuators is None:
        return commanded
    return np.where(np.asarray(actuators.failed, dtype=bool), np.nan, actuators.angle)
