"""CSAD's open-loop response in dp_hil against MCSimPython's CSAD 3-DOF model (issue 24).

MCSimPython (NTNU, GPL-3) is a reference to compare against, never a dependency: run this in
a scratch venv that has it, with this repository on the path, e.g.

    python3 -m venv /some/scratch && /some/scratch/bin/pip install MCSimPython==0.1.6 pyyaml
    PYTHONPATH=. /some/scratch/bin/python tools/csad_vs_mcsimpython.py

The same generalized-force steps drive both hulls (surge 2 N for 20 s, then sway 1 N for 20 s,
then a yaw moment of 0.3 N m for 20 s, from rest): dp_hil's plant (config/vessels/csad.yaml,
RK4 with 4 sub-steps at 50 Hz) and MCSimPython's CSADMan3DOF (its RK4 and its forward Euler at
the same 0.02 s). Then the same steps through CSAD's six azimuths in dp_hil (all at 0 deg, or
at 90 deg for sway; their thrust rate limit from the propellers' spin-up) against the
thrusters-free hull: what the thruster dynamics change. Prints the largest differences.
"""

from __future__ import annotations

import math

import numpy as np

DT = 0.02
STEPS = 3000  # 60 s


def demand(k: int) -> np.ndarray:
    t = k * DT
    if t < 20.0:
        return np.array([2.0, 0.0, 0.0])
    if t < 40.0:
        return np.array([0.0, 1.0, 0.0])
    return np.array([0.0, 0.0, 0.3])


def dp_hil_hull(substeps: int = 4) -> np.ndarray:
    from dp_hil.scenario.vessels import load_vessel
    from dp_plant.dynamics import rk4_step

    model = load_vessel("csad").model
    eta, nu = np.zeros(3), np.zeros(3)
    out = [np.concatenate([eta, nu])]
    for k in range(STEPS):
        eta, nu = rk4_step(eta, nu, demand(k), np.zeros(3), model, DT, substeps, None)
        out.append(np.concatenate([eta, nu]))
    return np.array(out)


def mcsim_hull(method: str) -> np.ndarray:
    from MCSimPython.simulator.csad import CSADMan3DOF

    vessel = CSADMan3DOF(DT, method=method)
    out = [np.concatenate([vessel.get_eta(), vessel.get_nu()])]
    for k in range(STEPS):
        vessel.integrate(0.0, 0.0, demand(k))
        out.append(np.concatenate([vessel.get_eta(), vessel.get_nu()]))
    return np.array(out)


def dp_hil_thrusters() -> np.ndarray:
    """The steps as thrust of the six azimuths (equal shares, no moment arm trickery: surge and
    sway as six equal thrusts along 0 / 90 deg; the yaw moment from bow and stern pairs)."""
    from dp_common.thrusters import thrust_matrix
    from dp_hil.scenario.vessels import load_vessel
    from dp_plant.plant import PlantConfig, initial_state, plant_step

    vessel = load_vessel("csad")
    cfg = PlantConfig(vessel.model, vessel.thrusters)
    state = initial_state(cfg, [0.0, 0.0, 0.0])
    out = [np.concatenate([state.eta, state.nu])]
    for k in range(STEPS):
        tau = demand(k)
        angle = math.pi / 2 if tau[1] != 0.0 or tau[2] != 0.0 else 0.0
        angles = np.full(6, angle)
        u = np.linalg.lstsq(thrust_matrix(vessel.thrusters, angles), tau, rcond=None)[0]
        state = plant_step(cfg, state, u, k * DT, DT, angles=angles).state
        out.append(np.concatenate([state.eta, state.nu]))
    return np.array(out)


def main() -> None:
    ours = dp_hil_hull()
    names = ("x", "y", "psi", "u", "v", "r")
    for method in ("RK4", "Euler"):
        theirs = mcsim_hull(method)
        worst = np.max(np.abs(ours - theirs), axis=0)
        scale = np.max(np.abs(ours), axis=0)
        print(f"dp_hil hull vs MCSimPython CSADMan3DOF ({method}, dt {DT} s, {STEPS} steps):")
        for n, w, s in zip(names, worst, scale, strict=True):
            print(f"  {n:>3}: max |diff| {w:.3e} (largest value {s:.3e}, relative {w / s:.2e})")
    same_step = np.max(np.abs(dp_hil_hull(substeps=1) - mcsim_hull("RK4")))
    print(f"dp_hil with one RK4 step per sample (MCSimPython's) vs its RK4: {same_step:.3e}")
    with_thrusters = dp_hil_thrusters()
    worst = np.max(np.abs(with_thrusters - ours), axis=0)
    print("dp_hil through CSAD's six azimuths vs the same steps on the hull alone:")
    for n, w in zip(names, worst, strict=True):
        print(f"  {n:>3}: max |diff| {w:.3e}")


if __name__ == "__main__":
    main()
