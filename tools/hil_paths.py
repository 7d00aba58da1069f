"""The loop through the vessel's equipment against the native topic path, side by side (issue
26's acceptance): each scenario through the graph in realtime, the control side reading the
plant's sensors/pose (native), the NMEA 0183 output over UDP (nmea) or NavSatFix + Imu (navsat),
and optionally the commands as the UDP datagram too (--commands-udp); per run the position RMS,
the largest excursion, the loop latency (the plant's: a sample sent to its command back), the
deadline misses and what the input node refused.

    python tools/hil_paths.py [--scenarios paper sea_moderate] [--rate-hz 50] [--out DIR]
    python tools/hil_paths.py --table DIR      # the table of runs made before

Runs go to DIR/<scenario>-<path>/ (default runs/hil_paths); ROS_DOMAIN_ID 97 unless set.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message

from dp_hil.bag.bagfile import read_bag
from dp_hil.graph.launcher import run_graph
from dp_hil.scenario.scenario import load_scenario

PATHS = ("native", "nmea", "navsat")


def input_report(bag: Path) -> dict[str, str]:
    """The sensor input node's last report in the bag (its counts)."""
    last: dict[str, str] = {}
    for m in read_bag(bag).messages:
        if m.topic == "/diagnostics":
            for status in deserialize_message(m.data, DiagnosticArray).status:
                if status.name == "sensor_input":
                    last = {v.key: v.value for v in status.values}
    return last


def row(name: str, folder: Path) -> dict[str, Any]:
    m = json.loads((folder / "metrics.json").read_text())
    g = m["graph"]
    counts = input_report(folder / "bag")
    return {
        "run": name,
        "position_rms_mm": 1e3 * m["position_rms_m"],
        "max_excursion_mm": 1e3 * m["max_position_error_m"],
        "final_error_mm": 1e3 * m["final_position_error_m"],
        "heading_rms_deg": m["heading_rms_deg"],
        "latency_p50_ms": g["latency_p50_ms"],
        "latency_p99_ms": g["latency_p99_ms"],
        "latency_max_ms": g["latency_max_ms"],
        "deadline_misses": g["deadline_misses"],
        "samples": g["samples"],
        "input_refused": sum(
            int(counts.get(k, 0))
            for k in ("malformed", "checksum", "jump", "frozen", "bad_heading", "stale")
        ),
    }


def table(rows: list[dict[str, Any]]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        cells = [f"{v:.3f}" if isinstance(v, float) else str(v) for v in r.values()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", nargs="+", default=["paper", "sea_moderate"])
    p.add_argument("--paths", nargs="+", default=list(PATHS), choices=PATHS)
    p.add_argument("--commands-udp", action="store_true", help="the commands as datagrams too")
    p.add_argument("--rate-hz", type=float, default=50.0)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--out", type=Path, default=Path("runs/hil_paths"))
    p.add_argument("--table", type=Path, default=None, help="only the table of DIR's runs")
    args = p.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", "97")
    if args.table is not None:
        folders = sorted(f for f in args.table.iterdir() if (f / "metrics.json").exists())
        if not folders:
            print(f"hil_paths: no runs in {args.table}", file=sys.stderr)
            return 2
        print(table([row(f.name, f) for f in folders]))
        return 0
    rows = []
    for name in args.scenarios:
        scn = load_scenario(Path("config/scenarios") / f"{name}.yaml").with_timing(
            rate_hz=args.rate_hz, duration_s=args.duration
        )
        for path in args.paths:
            tag = f"{name}-{path}" + ("-udp" if args.commands_udp else "")
            out = args.out / tag
            print(f"{tag}: {scn.duration_s:g} s realtime at {args.rate_hz:g} Hz", file=sys.stderr)
            run_graph(
                scn, "realtime", out, progress=None, sensor_input=path,
                commands_udp=args.commands_udp,
            )  # fmt: skip
            rows.append(row(tag, out))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
