"""The ensemble loop: N independent vessels stepped together through the same cores, no ROS.

Every core works on a leading batch axis (`dp_common.frames`: vectors (N, 3), per-vessel
scalars (N, 1)), so one Python step of this loop advances all N runs with numpy doing the
arithmetic; per member the result equals `closed_loop.simulate` of that member's scenario to
rounding (the tests hold it to 1e-12). Members share the sample time, the duration, the node
structure (which components, which control law, the thrusters) and differ in anything numeric:
the seed, the initial state, the setpoint, the environment's speeds, directions and sea state,
the estimator's wave period, gains.

How members are batched (`stack`): a configuration field equal in every member stays as it is
(shared); a float that differs becomes an (N, 1) array, a vector (N, k); integers, flags, names
and matrices must agree, else a ValueError names the field. States are stacked always.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from dp_allocation.allocation import allocate
from dp_common.arrays import FloatArray
from dp_common.frames import mv
from dp_control.controller import ControllerState, controller_step
from dp_hil.scenario.scenario import Scenario
from dp_hil.sim.trajectory import Trajectory
from dp_observer.driver import NavigationTrack, ObserverTrack, navigate, track
from dp_plant.environment import PART_NAMES
from dp_plant.plant import initial_state, plant_step, true_pose
from dp_plant.plausibility import ImplausibleRun, implausible
from dp_plant.sensors import measure


def stack(items: Sequence[Any], name: str, share: bool = True) -> Any:
    """One value for a batch from the members' values (module doc). share: keep a value that
    all members have in common as it is (configurations); False: stack every float (states)."""
    first = items[0]
    if all(x is first for x in items) and (share or first is None):
        return first
    if dataclasses.is_dataclass(first) and not isinstance(first, type):
        kind = type(first)
        if any(type(x) is not kind for x in items):
            kinds = sorted({type(x).__name__ for x in items})
            raise ValueError(f"{name}: the members differ in kind ({', '.join(kinds)})")
        batch = object.__new__(kind)
        for f in dataclasses.fields(first):
            values = [getattr(x, f.name) for x in items]
            object.__setattr__(batch, f.name, stack(values, f"{name}.{f.name}", share))
        return batch
    if isinstance(first, tuple):
        if any(not isinstance(x, tuple) or len(x) != len(first) for x in items):
            raise ValueError(f"{name}: the members differ in length")
        if share and all(_same(x, first) for x in items):
            return first
        parts = [stack([x[i] for x in items], f"{name}[{i}]", share) for i in range(len(first))]
        return type(first)(*parts) if hasattr(first, "_fields") else tuple(parts)
    if isinstance(first, float | np.floating) or (
        isinstance(first, np.ndarray) and first.dtype.kind == "f"
    ):
        arrays = [np.asarray(x, dtype=float) for x in items]
        if share and all(_same(a, arrays[0]) for a in arrays):
            return first
        if any(a.shape != arrays[0].shape for a in arrays):
            raise ValueError(f"{name}: the members differ in shape")
        if arrays[0].ndim >= 2 and share:
            raise ValueError(f"{name}: the members differ; a batch shares its matrices")
        out = np.stack(arrays)
        return out[:, None] if arrays[0].ndim == 0 else out
    if all(_same(x, first) for x in items):
        return first
    if not share and all(isinstance(x, int) and not isinstance(x, bool) for x in items):
        return np.array(items)  # the seeds
    raise ValueError(
        f"{name}: the members differ ({items[0]!r} and others); a batch shares it, so run "
        "such members in separate batches"
    )


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    try:
        return bool(a == b)
    except ValueError:  # dataclasses holding arrays
        return a is b


def simulate_ensemble(members: Sequence[Scenario]) -> list[Trajectory]:
    """Run the members' scenarios together; returns one Trajectory per member, each equal to
    `simulate(member)` to rounding."""
    if not members:
        raise ValueError("ensemble: no members")
    first = members[0]
    for attr in ("dt", "steps", "observer_thrust"):
        values = {getattr(m, attr) for m in members}
        if len(values) > 1:
            raise ValueError(f"ensemble: the members differ in {attr} ({sorted(values)})")
    for part in ("current", "wind", "waves"):
        on = {getattr(m.plant.config.environment, part).on for m in members}
        if len(on) > 1:
            raise ValueError(f"ensemble: {part} is on in some members and off in others")
    n_steps, dt, size = first.steps, first.dt, len(members)
    plant_cfg = stack([m.plant.config for m in members], "plant")
    obs_cfg = stack([m.observer.config for m in members], "observer")
    alloc_cfg = stack([m.allocator.config for m in members], "allocator")
    ctl_cfg = stack([m.controller.config for m in members], "controller")
    sensors = stack([m.plant.sensors for m in members], "sensors")
    est_cfg = stack([m.observer.estimator for m in members], "estimator")
    seeds = np.array([m.plant.seed for m in members])
    eta_d = np.stack([m.eta_d for m in members])
    eta0 = np.stack([m.eta0 for m in members])
    bounds = stack([m.plant.plausible for m in members], "plausible")
    state = stack(
        [initial_state(m.plant.config, m.eta0, m.nu0, m.plant.seed) for m in members],
        "state",
        share=False,
    )
    n_thr = len(first.plant.config.thrusters)
    t = np.arange(n_steps + 1, dtype=float) * dt
    eta, nu, d_hat, eta_hat, nu_hat = (np.zeros((size, n_steps + 1, 3)) for _ in range(5))
    tau_cmd, tau_applied, d_true = (np.zeros((size, n_steps, 3)) for _ in range(3))
    u_cmd, u_applied = (np.zeros((size, n_steps, n_thr)) for _ in range(2))
    environment = np.zeros((size, n_steps, len(PART_NAMES)))
    nav: NavigationTrack | None = None
    obs: ObserverTrack | None = None
    thrust: FloatArray | None = None
    ctl = ControllerState()
    for k in range(n_steps + 1):
        eta[:, k], nu[:, k] = true_pose(state), state.nu
        m = measure(sensors, seeds, k, eta[:, k], nu[:, k])
        eta_hat[:, k], nu_hat[:, k], nav = navigate(est_cfg, nav, m.eta, m.nu, thrust, dt, m.fix)
        d_hat[:, k], obs = track(obs_cfg, obs, nu_hat[:, k], thrust, dt)
        if k == n_steps:
            break
        out, ctl = controller_step(
            ctl_cfg, ctl, float(t[k]), eta_hat[:, k], nu_hat[:, k], d_hat[:, k], eta_d
        )
        tau_cmd[:, k] = out.tau
        u_cmd[:, k] = allocate(alloc_cfg, tau_cmd[:, k]).u
        step = plant_step(plant_cfg, state, u_cmd[:, k], float(t[k]), dt)
        reason = implausible(bounds, eta0, step)
        if reason:
            raise ImplausibleRun(
                f"the vessel left any plausible state at t = {t[k]:.3f} s: {reason}"
            )
        u_applied[:, k], tau_applied[:, k], d_true[:, k] = (
            step.u_applied,
            step.tau_applied,
            step.d,
        )
        environment[:, k] = step.environment
        if first.observer_thrust == "applied":
            thrust = step.tau_applied
        elif first.observer_thrust == "allocated":
            thrust = mv(alloc_cfg.B, u_cmd[:, k])
        else:
            thrust = tau_cmd[:, k]
        state = step.state
    names = first.plant.config.thruster_names
    return [
        Trajectory(
            t,
            eta[i],
            nu[i],
            d_hat[i],
            tau_cmd[i],
            u_cmd[i],
            u_applied[i],
            tau_applied[i],
            d_true[i],
            names,
            eta_hat[i],
            nu_hat[i],
            environment[i],
        )
        for i in range(size)
    ]
