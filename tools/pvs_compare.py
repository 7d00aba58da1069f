"""One vessel in one process, side by side in one sitting: PythonVehicleSimulator's supply-vessel
DP loop (nonlinear PID, allocation, 6-DOF dynamics, Euler; Fossen's reference code) against
dp_hil's in-process loop (observer, backstepping with the fuzzy approximator, allocation, RK4
with its sub-steps, every check), in steps per second.

PythonVehicleSimulator is GPL and not a dependency: fetch it into a scratch folder and name it,

    git clone https://github.com/cybergalactic/PythonVehicleSimulator /scratch/pvs
    python tools/pvs_compare.py --pvs /scratch/pvs [--steps 20000] [--repeats 3]

Its loop is timed as its `simulate` steps it (DPcontrol, dynamics, attitudeEuler) with the
states stored into a preallocated table (its own `simulate` grows the table with np.vstack every
step, which makes its rate fall with the run's length; that rate is printed too). Each figure is
the best of --repeats runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dp_hil.scenario.scenario import load_scenario
from dp_hil.sim.closed_loop import simulate

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("paper", "sea_moderate")


def best_rate(run: Callable[[], int], repeats: int) -> float:
    """The best steps/s of `repeats` calls of run (which returns its number of steps)."""
    rates = []
    for _ in range(repeats):
        started = time.perf_counter()
        steps = run()
        rates.append(steps / (time.perf_counter() - started))
    return max(rates)


def pvs_loops(pvs: Path, steps: int, dt: float) -> tuple[Callable[[], int], Callable[[], int]]:
    """(its step loop with a preallocated table, its own simulate) for the supply vessel."""
    sys.path.insert(0, str(pvs / "src"))
    from python_vehicle_simulator.lib.gnc import attitudeEuler
    from python_vehicle_simulator.lib.mainLoop import simulate as pvs_simulate
    from python_vehicle_simulator.vehicles.supply import supply

    def fresh() -> object:
        return supply("DPcontrol", 4.0, 4.0, 50.0, 0.5, -20.0)

    def stepped() -> int:
        vessel = fresh()
        eta = np.zeros(6)
        nu, u_actual = vessel.nu, vessel.u_actual  # type: ignore[attr-defined]
        table = np.empty((steps + 1, 12 + 2 * vessel.dimU))  # type: ignore[attr-defined]
        for i in range(steps + 1):
            u_control = vessel.DPcontrol(eta, nu, dt)  # type: ignore[attr-defined]
            table[i] = np.concatenate([eta, nu, u_control, u_actual])
            nu, u_actual = vessel.dynamics(eta, nu, u_actual, u_control, dt)  # type: ignore[attr-defined]
            eta = attitudeEuler(eta, nu, dt)
        return steps + 1

    def as_published() -> int:
        pvs_simulate(steps, dt, fresh())
        return steps + 1

    return stepped, as_published


def dp_hil_loop(name: str, steps: int) -> Callable[[], int]:
    base = load_scenario(ROOT / "config" / "scenarios" / f"{name}.yaml")
    case = base.with_timing(steps / base.plant.rate_hz, None)

    def run() -> int:
        simulate(case)
        return case.steps

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pvs", type=Path, required=True, help="a PythonVehicleSimulator checkout")
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if not (args.pvs / "src" / "python_vehicle_simulator").is_dir():
        parser.error(f"--pvs {args.pvs}: no src/python_vehicle_simulator in it")
    stepped, as_published = pvs_loops(args.pvs, args.steps, 0.02)
    rows = [
        ("PythonVehicleSimulator supply DP (stepped, table preallocated)", stepped),
        ("PythonVehicleSimulator supply DP (its simulate, np.vstack)", as_published),
        *((f"dp_hil in-process loop, {n}", dp_hil_loop(n, args.steps)) for n in SCENARIOS),
    ]
    rates = {label: best_rate(run, args.repeats) for label, run in rows}
    reference = rates[rows[0][0]]
    print(f"| loop ({args.steps} steps, best of {args.repeats}) | steps/s | of PVS stepped |")
    print("|---|---|---|")
    for label, rate in rates.items():
        print(f"| {label} | {rate:,.0f} | {rate / reference:.2f}x |")


if __name__ == "__main__":
    main()
