"""DP capability plot (DNV-ST-0111 level-3 kind, time domain): per environment direction, the
largest wind speed the vessel holds position and heading within tolerance, by bisection over
time-domain runs of the ensemble loop (the directions of a bisection round as one batch), in
parallel on Dask.

The environment of a wind speed U [m/s, full scale] comes from one direction (relative to the
setpoint heading) for wind, waves and current alike (co-linear): the scenario's current speed,
and a fully developed Pierson-Moskowitz sea of that wind, Hs = 0.21 U^2 / g, Tp = 2 pi U /
(0.877 g) (Tp in [3, 25] s, Hs at most 14 m: the wave model's range), gusts as in the scenario.
This classic wind-sea relation stands in for the standard's own Beaufort table, which is not
available here; the plant Froude-scales everything to the model. Held: over the run after
`settle_s`, the position error stays below `position_m` and the heading error below
`heading_deg` (model scale).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from dp_hil.scenario.scenario import merged, read_scenario_data, scenario_from_dict

GRAVITY = 9.81


@dataclass(frozen=True)
class Tolerance:
    position_m: float = 0.05  # model scale (3.5 m at full scale)
    heading_deg: float = 3.0
    settle_s: float = 10.0


def sea_of_wind(speed: float) -> tuple[float, float]:
    """(Hs [m], Tp [s]) of a fully developed Pierson-Moskowitz sea of wind speed [m/s]."""
    hs = 0.21 * speed**2 / GRAVITY
    tp = min(25.0, max(3.0, 2.0 * math.pi * speed / (0.877 * GRAVITY)))
    return min(hs, 14.0), tp


def environment(data: dict[str, Any], speed: float, from_deg: float) -> dict[str, Any]:
    """The scenario with wind, waves and current of `speed` coming from `from_deg` relative to
    the setpoint heading (0: head-on)."""
    heading = float((data.get("setpoint") or {}).get("psi_deg", 0.0))
    towards = (heading + from_deg + 180.0) % 360.0
    hs, tp = sea_of_wind(speed)
    return merged(
        data,
        {
            "wind": {"speed_mps": speed, "direction_deg": towards},
            "waves": {"hs_m": hs, "tp_s": tp, "gamma": 1.0, "direction_deg": towards},
            "current": {"direction_deg": towards},
            "estimator": {"wave_period_s": tp / math.sqrt(70.0)},
        },
    )


def held(run: Any, scn: Any, tol: Tolerance) -> bool:
    """Position and heading within tolerance over the run after the settling time."""
    from dp_hil.sim.metrics import errors

    after = run.t >= tol.settle_s
    pos, head = errors(run, scn.eta_d)
    return bool(
        np.all(np.isfinite(pos))
        and pos[after].max() < tol.position_m
        and head[after].max() < tol.heading_deg
    )


def held_all(cases: list[dict[str, Any]], tol: Tolerance) -> list[bool]:
    """Which of the cases (scenario data) hold, all through the ensemble loop at once."""
    from dp_hil.sim.ensemble import simulate_ensemble

    scenarios = [scenario_from_dict(c) for c in cases]
    runs = simulate_ensemble(scenarios)
    return [held(run, scn, tol) for run, scn in zip(runs, scenarios, strict=True)]


def direction_limits(
    data: dict[str, Any], directions: list[float], tol: Tolerance, top: float, steps: int
) -> list[dict[str, Any]]:
    """Bisection on the wind speed in [0, top] for each direction (one Dask task): every round
    runs the directions still open as one ensemble, each at its own trial speed."""
    started = time.perf_counter()
    lo = dict.fromkeys(directions, 0.0)
    hi = dict.fromkeys(directions, top)
    runs = dict.fromkeys(directions, 1)
    at_top = held_all([environment(data, top, d) for d in directions], tol)
    capped = {d for d, ok in zip(directions, at_top, strict=True) if ok}
    open_ = [d for d in directions if d not in capped]
    for _ in range(steps if open_ else 0):
        mids = {d: 0.5 * (lo[d] + hi[d]) for d in open_}
        for d, ok in zip(
            open_, held_all([environment(data, mids[d], d) for d in open_], tol), strict=True
        ):
            runs[d] += 1
            if ok:
                lo[d] = mids[d]
            else:
                hi[d] = mids[d]
    seconds = time.perf_counter() - started
    return [
        {
            "from_deg": d,
            "speed_mps": top if d in capped else lo[d],
            "runs": runs[d],
            "capped": d in capped,
            "seconds": seconds,
        }
        for d in directions
    ]


def capability(
    scenario: Path,
    laws: dict[str, dict[str, Any]],
    client: Any,
    step_deg: float = 15.0,
    tol: Tolerance = Tolerance(),
    top: float = 30.0,
    steps: int = 6,
    duration_s: float = 60.0,
    rate_hz: float | None = None,
) -> dict[str, list[dict[str, Any]]]:
    """law -> per-direction limits; per law the directions are split into as many Dask tasks
    as the cluster has workers per law, each an ensemble bisection."""
    base = read_scenario_data(scenario)
    if rate_hz is not None:
        base = {**base, "rate_hz": rate_hz}
    directions = [float(d) for d in np.arange(0.0, 360.0, step_deg)]
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    chunks = max(1, min(len(directions), math.ceil(workers / len(laws))))
    parts = [directions[i::chunks] for i in range(chunks)]
    futures: dict[str, list[Any]] = {}
    for law, over in laws.items():
        data = merged(base, {**over, "duration_s": duration_s})
        scenario_from_dict(environment(data, top, 0.0))  # bad input fails here, not on a worker
        futures[law] = [
            client.submit(direction_limits, data, part, tol, top, steps, pure=False)
            for part in parts
        ]
    results = {}
    for law, fs in futures.items():
        rows = [row for f in fs for row in f.result()]
        results[law] = sorted(rows, key=lambda r: float(r["from_deg"]))
    return results


def polar_plot(results: dict[str, list[dict[str, Any]]], path: Path, title: str) -> Path:
    from matplotlib.figure import Figure  # no pyplot, no backend chosen (dp_hil.analysis.figures)
    from matplotlib.projections.polar import PolarAxes

    fig = Figure(figsize=(7, 7), layout="constrained")
    ax = cast(PolarAxes, fig.add_subplot(projection="polar"))
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)  # clockwise, as a compass: 90 deg = from starboard
    for law, rows in results.items():
        theta = np.radians([r["from_deg"] for r in rows] + [rows[0]["from_deg"]])
        speed = [r["speed_mps"] for r in rows] + [rows[0]["speed_mps"]]
        ax.plot(theta, speed, marker="o", label=law)
    ax.set_title(title, fontsize=10)
    ax.set_rlabel_position(135)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.12), fontsize="small")
    fig.savefig(path, dpi=150)
    return path


def table(results: dict[str, list[dict[str, Any]]]) -> str:
    laws: Sequence[str] = list(results)
    lines = ["| from [deg] | " + " | ".join(f"{law} [m/s]" for law in laws) + " |"]
    lines.append("|---" * (len(laws) + 1) + "|")
    for i, row in enumerate(results[laws[0]]):
        cells = []
        for law in laws:
            r = results[law][i]
            cells.append(f"{r['speed_mps']:.1f}{'+' if r['capped'] else ''}")
        lines.append(f"| {row['from_deg']:.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
