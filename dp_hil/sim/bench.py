"""Ensemble benchmark: vessel-steps per second of the single-vessel loop and of the ensemble loop
for several batch sizes, in one run, on the same scenarios; and where a step's time goes.

Method: each scenario is cut to `duration_s`; the members of a batch differ by their seed (the
sea, the gusts and the sensor noise). Wall time by `time.perf_counter` around the whole loop
(set-up and the per-member Trajectory included). The breakdown runs the largest batch once more
under cProfile and reports each core's cumulative share (profiling slows everything about
equally; the shares are what it is for).
"""

from __future__ import annotations

import cProfile
import pstats
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dp_hil.scenario.scenario import Scenario, merged, read_scenario_data, scenario_from_dict

# the cores a step calls, by the function that is their entry point
CORES = {
    "sensors (measure)": ("sensors.py", "measure"),
    "estimator (navigate)": ("driver.py", "navigate"),
    "observer (track)": ("driver.py", "track"),
    "controller (controller_step)": ("controller.py", "controller_step"),
    "allocation (allocate)": ("allocation.py", "allocate"),
    "plant (plant_step)": ("plant.py", "plant_step"),
    "  environment (Weather.step)": ("environment.py", "step"),
    "  wave motion (WaveField.motion)": ("environment.py", "motion"),
    "  RK4 of the hull (rk4_step)": ("dynamics.py", "rk4_step"),
}


def members(path: Path, size: int, duration_s: float) -> list[Scenario]:
    data = merged(read_scenario_data(path), {"duration_s": duration_s})
    seed = int((data.get("environment") or {}).get("seed", 0))
    return [
        scenario_from_dict(merged(data, {"environment": {"seed": seed + i}})) for i in range(size)
    ]


def _timed(run: Any) -> float:
    started = time.perf_counter()
    run()
    return time.perf_counter() - started


def benchmark(path: Path, sizes: Sequence[int], duration_s: float) -> dict[str, Any]:
    """Vessel-steps/s of the single loop and of the ensemble per batch size."""
    from dp_hil.sim.closed_loop import simulate
    from dp_hil.sim.ensemble import simulate_ensemble

    one = members(path, 1, duration_s)[0]
    steps = one.steps
    row: dict[str, Any] = {"scenario": one.name, "steps": steps, "duration_s": duration_s}
    row["single_loop"] = steps / _timed(lambda: simulate(one))
    row["ensemble"] = {}
    for n in sizes:
        batch = members(path, n, duration_s)
        row["ensemble"][n] = n * steps / _timed(lambda b=batch: simulate_ensemble(b))
    return row


def breakdown(path: Path, size: int, duration_s: float) -> dict[str, float]:
    """Each core's share of the ensemble loop's time (cProfile, cumulative)."""
    from dp_hil.sim.ensemble import simulate_ensemble

    batch = members(path, size, duration_s)
    profile = cProfile.Profile()
    profile.runcall(simulate_ensemble, batch)
    stats: Any = pstats.Stats(profile).stats  # type: ignore[attr-defined]
    total = max(ct for (_, _, fn), (_, _, _, ct, _) in stats.items() if fn == "simulate_ensemble")
    shares = {}
    for label, (file, func) in CORES.items():
        cum = max(  # of same-named functions in one file the outer one holds the inner
            (
                ct
                for (f, _, fn), (_, _, _, ct, _) in stats.items()
                if fn == func and f.endswith(file)
            ),
            default=0.0,
        )
        shares[label] = cum / total
    shares["loop, stacking, trajectories"] = 1.0 - sum(
        v for k, v in shares.items() if not k.startswith(" ")
    )
    return shares


def table(rows: list[dict[str, Any]], sizes: Sequence[int]) -> str:
    head = "| scenario | steps | single loop [steps/s] | " + " | ".join(
        f"N = {n} [vessel-steps/s]" for n in sizes
    )
    lines = [head + f" | N = {sizes[-1]} / single |", "|---" * (len(sizes) + 4) + "|"]
    for r in rows:
        cells = " | ".join(f"{r['ensemble'][n]:,.0f}" for n in sizes)
        ratio = r["ensemble"][sizes[-1]] / r["single_loop"]
        lines.append(
            f"| {r['scenario']} | {r['steps']} | {r['single_loop']:,.0f} | {cells} | {ratio:.0f}x |"
        )
    return "\n".join(lines)


def breakdown_table(name: str, shares: dict[int, dict[str, float]]) -> str:
    """One column per batch size."""
    sizes = list(shares)
    head = f"| where the time goes ({name}) | " + " | ".join(f"N = {n}" for n in sizes) + " |"
    lines = [head, "|---" * (len(sizes) + 1) + "|"]
    for label in shares[sizes[0]]:
        cells = " | ".join(f"{100 * shares[n][label]:.0f} %" for n in sizes)
        lines.append(f"| {label} | {cells} |")
    return "\n".join(lines)
