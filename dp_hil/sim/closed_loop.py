"""The reference closed loop: the four cores wired in one process, no ROS.

Per sample k, in the order the node graph does it:
  plant      the true pose (incl. wave-frequency motion) and the sensor sample of k
  observer   eta_hat_k, nu_hat_k from the sensor sample       (`driver.navigate`; ideal: the truth)
             d_hat_k from nu_hat_k and the thrust over [t_k-1, t_k] (eq 7-8 / 24, `driver.track`)
  controller tau_k = controller_step(eta_hat_k, nu_hat_k, d_hat_k, eta_d) (eq 12-15, 27)
  allocator  u_k = allocate(tau_k)                                (B^-1, limits)
  plant      u_applied = sat(u_k), tau_applied = B u_applied       (eq 22, 4), integrate to k+1
The observer's thrust input is the applied B tau_p (eq 24), the allocated B u, or the commanded
tau_k (eq 8), by `observer_thrust`. The graph in lockstep mode must reproduce this sample for
sample; every core config comes from the scenario's node settings, as in the nodes.
"""

from __future__ import annotations

import numpy as np

from dp_allocation.allocation import allocate
from dp_common.arrays import FloatArray
from dp_control.controller import ControllerState, adaptive_peak, controller_step
from dp_hil.scenario.scenario import Scenario
from dp_hil.sim.trajectory import Trajectory
from dp_observer.driver import NavigationTrack, ObserverTrack, navigate, track
from dp_plant.environment import PART_NAMES
from dp_plant.plant import initial_state, plant_step, true_pose
from dp_plant.plausibility import ImplausibleRun, implausible
from dp_plant.sensors import measure


def simulate(scn: Scenario) -> Trajectory:
    """Run the scenario for scn.steps samples; returns states 0..N and controls 0..N-1.
    Raises ImplausibleRun when the vessel leaves every plausible state (dp_plant.plausibility)."""
    return simulate_with_adaptation(scn)[0]


def simulate_with_adaptation(scn: Scenario) -> tuple[Trajectory, FloatArray]:
    """simulate(), plus the adaptive states per sample: (max |omega_hat|, max |eps_hat|) after
    each controller step, shape (N, 2); zeros without the fuzzy compensator."""
    n_steps, dt = scn.steps, scn.dt
    plant_cfg, obs_cfg = scn.plant.config, scn.observer.config
    alloc_cfg, ctl_cfg = scn.allocator.config, scn.controller.config
    n_thr = len(plant_cfg.thrusters)
    t = np.arange(n_steps + 1, dtype=float) * dt
    eta = np.zeros((n_steps + 1, 3))
    nu = np.zeros((n_steps + 1, 3))
    d_hat = np.zeros((n_steps + 1, 3))
    tau_cmd = np.zeros((n_steps, 3))
    u_cmd = np.zeros((n_steps, n_thr))
    u_applied = np.zeros((n_steps, n_thr))
    tau_applied = np.zeros((n_steps, 3))
    d_true = np.zeros((n_steps, 3))
    eta_hat = np.zeros((n_steps + 1, 3))
    nu_hat = np.zeros((n_steps + 1, 3))
    environment = np.zeros((n_steps, len(PART_NAMES)))
    sensors, est_cfg, seed = scn.plant.sensors, scn.observer.estimator, scn.plant.seed
    nav: NavigationTrack | None = None

    state = initial_state(plant_cfg, scn.eta0, scn.nu0, scn.plant.seed)
    obs: ObserverTrack | None = None
    thrust: FloatArray | None = None  # what the observer is fed for the last period
    ctl = ControllerState()
    adaptive = np.zeros((n_steps, 2))
    for k in range(n_steps + 1):
        eta[k], nu[k] = true_pose(state), state.nu
        m = measure(sensors, seed, k, eta[k], state.nu)
        eta_hat[k], nu_hat[k], nav = navigate(est_cfg, nav, m.eta, m.nu, thrust, dt)
        d_hat[k], obs = track(obs_cfg, obs, nu_hat[k], thrust, dt)
        if k == n_steps:
            break
        out, ctl = controller_step(
            ctl_cfg, ctl, float(t[k]), eta_hat[k], nu_hat[k], d_hat[k], scn.eta_d
        )
        adaptive[k] = adaptive_peak(ctl)
        tau_cmd[k] = out.tau
        u_cmd[k] = allocate(alloc_cfg, tau_cmd[k]).u
        step = plant_step(plant_cfg, state, u_cmd[k], float(t[k]), dt)
        reason = implausible(scn.plant.plausible, scn.eta0, step)
        if reason:  # as the plant node: the run fails, it has no result
            raise ImplausibleRun(
                f"the vessel left any plausible state at t = {t[k]:.3f} s: {reason}"
            )
        u_applied[k], tau_applied[k], d_true[k] = step.u_applied, step.tau_applied, step.d
        environment[k] = step.environment
        if scn.observer_thrust == "applied":
            thrust = step.tau_applied
        elif scn.observer_thrust == "allocated":
            thrust = alloc_cfg.B @ u_cmd[k]
        else:
            thrust = tau_cmd[k]
        state = step.state
    traj = Trajectory(
        t,
        eta,
        nu,
        d_hat,
        tau_cmd,
        u_cmd,
        u_applied,
        tau_applied,
        d_true,
        plant_cfg.thruster_names,
        eta_hat,
        nu_hat,
        environment,
    )
    return traj, adaptive
