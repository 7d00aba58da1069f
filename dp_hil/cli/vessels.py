"""`dp-hil vessels`: the vessel library (config/vessels/*.yaml) with each vessel's scale, M and
D, its thrusters (kind, position, limits, slew, rates) and its source; or one vessel or vessel
file, checked as a scenario would check it."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from dp_hil.cli import options

NAME = "vessels"
HELP = "the vessel library: each vessel's thrusters, limits, scale and source"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "vessel",
        nargs="?",
        default=None,
        help="a vessel of the library (e.g. csad) or a vessel file (default: every vessel)",
    )
    options.json_flag(p, "print the vessels as JSON on stdout")


def _limit(value: float) -> Any:
    return value if math.isfinite(value) else None


def _thruster_row(t: Any) -> dict[str, Any]:
    return {
        "name": t.name,
        "type": str(t.kind),
        "x_m": t.x,
        "y_m": t.y,
        "angle_deg": round(math.degrees(t.line), 6),
        "max_thrust_N": _limit(t.max_thrust_N),
        "max_astern_N": _limit(t.astern_N),
        "angle_range_deg": [round(math.degrees(a), 6) for a in t.angle_range]
        if t.angle_range is not None
        else None,
        "slew_deg_s": _limit(round(math.degrees(t.slew_rate), 6)) if t.rotates else None,
        "forbidden_deg": [[round(math.degrees(a), 6) for a in s] for s in t.forbidden],
        "time_constant_s": t.time_constant_s,
        "rate_limit_N_s": _limit(t.rate_limit_N_s),
    }


def _row(v: Any) -> dict[str, Any]:
    return {
        "name": v.name,
        "description": v.description,
        "source": v.source,
        "scale": v.scale,
        "M": v.model.M.tolist(),
        "D": v.model.D.tolist(),
        "thrusters": [_thruster_row(t) for t in v.thrusters],
        "wind": v.wind,
        "waves": v.waves,
    }


def _text(row: dict[str, Any]) -> list[str]:
    scale = "full scale" if row["scale"] == 1.0 else f"1:{row['scale']:g}"
    lines = [f"{row['name']}: {row['description']} ({scale})", f"  source: {row['source']}"]
    lines.append("  M diag " + ", ".join(f"{row['M'][i][i]:.6g}" for i in range(3)))
    lines.append("  D diag " + ", ".join(f"{row['D'][i][i]:.6g}" for i in range(3)))
    for t in row["thrusters"]:

        def n(value: Any, unit: str) -> str:
            return "unlimited" if value is None else f"{value:g} {unit}"

        parts = [
            f"    {t['name']:<16} {t['type']:<8} at ({t['x_m']:g}, {t['y_m']:g}) m",
            f"angle {t['angle_deg']:g} deg",
            f"ahead {n(t['max_thrust_N'], 'N')}, astern {n(t['max_astern_N'], 'N')}",
        ]
        if t["type"] == "azimuth":
            free = t["angle_range_deg"] is None
            parts.append("free" if free else f"range {t['angle_range_deg']} deg")
            parts.append(f"slew {n(t['slew_deg_s'], 'deg/s')}")
            if t["forbidden_deg"]:
                parts.append(f"forbidden {t['forbidden_deg']} deg")
        if t["rate_limit_N_s"] is not None:
            parts.append(f"rate {t['rate_limit_N_s']:g} N/s")
        if t["time_constant_s"]:
            parts.append(f"lag {t['time_constant_s']:g} s")
        lines.append(", ".join(parts))
    return lines


def main(args: argparse.Namespace) -> int:
    from dp_hil.scenario.vessels import library, load_vessel

    names = [args.vessel] if args.vessel is not None else list(library())
    rows = [_row(load_vessel(n)) for n in names]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for row in rows:
        print("\n".join(_text(row)))
    return 0
