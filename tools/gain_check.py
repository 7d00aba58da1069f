"""The gain criterion (docs/sampling.md) against the in-process loop: prints, per sample rate,
where the check starts to refuse K1 and K2 (rule 2: a pole at Re z <= 0; rule 1: unstable), and
what the in-process loop (RK4, the nonlinear cores, the paper scenario) does 3 % either side of
each bound; then the observer's K0 against the Nyquist frequency on a noisy sea.

    .venv/bin/python tools/gain_check.py            # about a minute here
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from dp_control.backstepping import BacksteppingConfig
from dp_control.controller import ControllerConfig
from dp_control.sampling import sampled_loop_problem
from dp_hil.scenario.scenario import Scenario, load_scenario
from dp_hil.sim.closed_loop import simulate
from dp_plant.plausibility import ImplausibleRun

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "scenarios" / "paper.yaml"
SEA = ROOT / "config" / "scenarios" / "sea_moderate.yaml"
I3 = np.eye(3)


def _config(k1: float, k2: float) -> ControllerConfig:
    return ControllerConfig(BacksteppingConfig(K1=k1 * I3, K2=k2 * I3))


def boundary(rate: float, gain: str, unstable: bool) -> float:
    """The scalar gain (K1 or K2, the other at the paper's) where the check starts to refuse."""
    lo, hi = (2.0 if gain == "K1" else 7.0), 1e5
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        k1, k2 = (mid, 7.0) if gain == "K1" else (2.0, mid)
        problem = sampled_loop_problem(_config(k1, k2), rate)
        refused = problem is not None and ("unstable" in problem or not unstable)
        lo, hi = (lo, mid) if refused else (mid, hi)
    return hi


def run_anyway(scn: Scenario, k1: float, k2: float) -> str:
    """The in-process loop with the gains on its core config, past the contract's check."""
    law = dataclasses.replace(scn.controller.config.law, K1=k1 * I3, K2=k2 * I3)  # type: ignore[type-var]
    controller = dataclasses.replace(scn.controller, config=ControllerConfig(law))
    try:
        traj = simulate(dataclasses.replace(scn, controller=controller))
    except ImplausibleRun as exc:
        return "fails: " + str(exc).split(": ", 1)[1]
    du = np.diff(traj.u_cmd, axis=0)
    reversals = int((np.sign(du[1:]) * np.sign(du[:-1]) < 0).sum())
    return f"stable, peak |u| {np.abs(traj.u_cmd).max():.3g} N, thrust reversals {reversals}"


def gains() -> None:
    for rate in (20.0, 100.0, 200.0):
        scn = load_scenario(PAPER).with_timing(duration_s=10.0, rate_hz=rate)
        for gain in ("K1", "K2"):
            rule2, rule1 = boundary(rate, gain, False), boundary(rate, gain, True)
            t = 1.0 / rate
            print(
                f"{rate:g} Hz {gain}: rule 2 from {rule2:.4g} ({gain} T = {rule2 * t:.3f}), "
                f"unstable from {rule1:.4g} ({rule1 * t:.3f})"
            )
            for bound, name in ((rule2, "rule 2"), (rule1, "rule 1")):
                for f in (0.97, 1.03):
                    g = f * bound
                    k1, k2 = (g, 7.0) if gain == "K1" else (2.0, g)
                    ok = sampled_loop_problem(_config(k1, k2), rate) is None
                    verdict = "accepted" if ok else "refused"
                    print(f"  {gain} = {g:8.4g} ({f:g} x {name}, {verdict:8s}): "
                          f"{run_anyway(scn, k1, k2)}")


def observer() -> None:
    base = load_scenario(SEA).with_params({"controller": {"law": "backstepping"}})
    base = base.with_timing(duration_s=60.0, rate_hz=20.0)
    print("observer K0 on sea_moderate (backstepping, noisy sensors), 20 Hz, after 20 s:")
    for k0_t in (0.1, 0.25, 0.5, 1.0, math.pi, 5.0, 20.0):
        k0 = k0_t * 20.0
        observer_settings = dataclasses.replace(
            base.observer,
            config=dataclasses.replace(base.observer.config, K0=k0 * I3),  # type: ignore[type-var]
        )
        traj = simulate(dataclasses.replace(base, observer=observer_settings))
        late = traj.t[:-1] > 20.0
        err = traj.d_hat[:-1][late] - traj.d_true[late]
        du = np.abs(np.diff(traj.u_cmd, axis=0)).mean()
        verdict = "accepted" if k0_t <= math.pi else "refused"
        print(f"  K0 T = {k0_t:5.2f} ({verdict}): d_hat error RMS "
              f"{np.sqrt((err**2).mean(0)).round(3).tolist()} N, mean |du| per sample "
              f"{du:.3f} N")


if __name__ == "__main__":
    gains()
    observer()
