"""A real client nobody here wrote reads the vessel's NMEA 0183 (issue 26's acceptance): a
realtime graph with `--nmea`, its UDP stream checked sentence by sentence with pynmea2 (every
checksum) on its way to gpsd (Debian's `gpsd`, fed on a UDP source), whose reports `gpspipe -w`
prints; each gpsd fix (lat, lon, track, speed) against the plant's sensor sample of the same
time (truth + the sensor model's noise: `sensors/pose` in the bag) and its true velocity
(`truth/odometry`), read back from the bag with rosbags.

    .venv/bin/python tools/gpsd_check.py [SCENARIO] [--duration 20] [--domain 95]

Needs `apt-get install gpsd gpsd-clients`. Everything on 127.0.0.1. Writes runs/gpsd_check.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import Any

import pynmea2

from dp_common.gnss import Datum, parse_epoch
from dp_hil.graph.launcher import run_graph
from dp_hil.scenario.scenario import load_scenario
from dp_plant.nmea import utc

ROOT = Path(__file__).resolve().parents[1]
EPOCH = "2026-12-22T12:00:00Z"


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Tee(threading.Thread):
    """Receives the node's datagrams, parses each with pynmea2, forwards it to gpsd."""

    def __init__(self, port: int, to: int) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.2)
        self.to, self.stop = to, False
        self.kinds: dict[str, int] = {}
        self.bad: list[str] = []

    def run(self) -> None:
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        while not self.stop:
            try:
                data = self.sock.recv(4096)
            except TimeoutError:
                continue
            for text in data.decode("ascii", "replace").split():  # a datagram per device
                try:
                    s = pynmea2.parse(text, check=True)
                    self.kinds[s.sentence_type] = self.kinds.get(s.sentence_type, 0) + 1
                except pynmea2.ParseError as exc:
                    self.bad.append(f"{text}: {exc}")
            out.sendto(data, ("127.0.0.1", self.to))


def bag_samples(bag: Path) -> tuple[dict[int, tuple[float, float]], dict[int, tuple[float, float]]]:
    """stamp -> measured (north, east) of each fix; stamp -> true (speed, course deg)."""
    from rosbags.highlevel import AnyReader

    fixes, motion = {}, {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic.endswith("/sensors/pose"):
                m = reader.deserialize(raw, conn.msgtype)
                if m.pose.covariance[0] >= 0.0:
                    stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                    fixes[stamp] = (m.pose.pose.position.x, m.pose.pose.position.y)
            elif conn.topic.endswith("/truth/odometry"):
                m = reader.deserialize(raw, conn.msgtype)
                q, t = m.pose.pose.orientation, m.twist.twist
                psi = 2.0 * math.atan2(q.z, q.w)
                vn = math.cos(psi) * t.linear.x - math.sin(psi) * t.linear.y
                ve = math.sin(psi) * t.linear.x + math.cos(psi) * t.linear.y
                stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                motion[stamp] = (math.hypot(vn, ve), math.degrees(math.atan2(ve, vn)) % 360.0)
    return fixes, motion


def graph_into_gpsd(scn: Any, domain: int) -> tuple[str, Tee, Any, Any, Any]:
    """A realtime graph's NMEA through the tee into gpsd: what gpspipe -w printed, the tee, the
    run, and the bag's fixes and motion."""
    node_port, gpsd_udp, gpsd_tcp = free_port(), free_port(), free_port(socket.SOCK_STREAM)
    with tempfile.TemporaryDirectory() as tmp:
        gpsd = subprocess.Popen(
            ["gpsd", "-N", "-n", "-G", "-S", str(gpsd_tcp), "-F", f"{tmp}/gpsd.sock",
             f"udp://127.0.0.1:{gpsd_udp}"],
            start_new_session=True,
        )  # fmt: skip
        time.sleep(1.0)
        pipe = subprocess.Popen(
            ["gpspipe", "-w", f"127.0.0.1:{gpsd_tcp}"],
            stdout=subprocess.PIPE, text=True, start_new_session=True,
        )  # fmt: skip
        tee = Tee(node_port, gpsd_udp)
        tee.start()
        try:
            run = run_graph(
                scn, "realtime", Path(tmp) / "run", domain, "/cs2", progress=None,
                nmea=("127.0.0.1", node_port), param_overrides={"nmea": {"epoch": EPOCH}},
            )  # fmt: skip
            time.sleep(1.0)
        finally:
            tee.stop = True
            for proc in (pipe, gpsd):
                os.killpg(proc.pid, signal.SIGTERM)
            out, _ = pipe.communicate(timeout=10)
            gpsd.wait(timeout=10)
        fixes, motion = bag_samples(next((Path(tmp) / "run" / "bag").glob("*.mcap")))
    return out, tee, run, fixes, motion


def compare(
    tpv: list[dict[str, Any]], fixes: Any, motion: Any
) -> tuple[dict[str, float], int, int]:
    """The largest gpsd - sensor sample difference in position, speed and track; how many
    reports matched a sample by time, and how many of those carry the RMC/VTG motion."""
    epoch, datum = parse_epoch(EPOCH), Datum()
    worst = {"position_m": 0.0, "speed_mps": 0.0, "track_deg": 0.0}
    matched = with_motion = 0
    # each sensor sample's time as the sentences carry it (hhmmss.ss: 10 ms)
    by_time = {f"{utc(epoch, s):%H%M%S}.{utc(epoch, s).microsecond // 10000:02d}": s for s in fixes}
    for r in tpv:
        if "time" not in r or "lat" not in r:
            continue
        t = datetime.fromisoformat(r["time"].replace("Z", "+00:00"))
        stamp = by_time.get(f"{t:%H%M%S}.{t.microsecond // 10000:02d}")
        if stamp is None:
            continue
        matched += 1
        n, e = datum.local(r["lat"], r["lon"])
        fn, fe = fixes[stamp]
        worst["position_m"] = max(worst["position_m"], math.hypot(n - fn, e - fe))
        speed, course = motion.get(stamp, (math.nan, math.nan))
        if "track" not in r:  # gpsd's own estimate from the positions, not a sentence's
            continue
        with_motion += 1
        if "speed" in r:
            worst["speed_mps"] = max(worst["speed_mps"], abs(r["speed"] - speed))
        if speed > 1e-3:
            diff = abs((r["track"] - course + 180.0) % 360.0 - 180.0)
            worst["track_deg"] = max(worst["track_deg"], diff)
    return worst, matched, with_motion


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default=str(ROOT / "config/scenarios/sea_moderate.yaml"))
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--domain", type=int, default=95)
    args = p.parse_args()
    if shutil.which("gpsd") is None or shutil.which("gpspipe") is None:
        raise SystemExit("needs gpsd and gpspipe: apt-get install gpsd gpsd-clients")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    scn = load_scenario(args.scenario).with_timing(duration_s=args.duration)
    out, tee, run, fixes, motion = graph_into_gpsd(scn, args.domain)
    reports = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    tpv = [r for r in reports if r.get("class") == "TPV" and r.get("mode", 0) >= 2]
    worst, matched, with_motion = compare(tpv, fixes, motion)
    lines = [
        f"# gpsd on the NMEA feed of a realtime graph: {scn.name}, {args.duration:g} s",
        "",
        f"- sentences through the tee: {sum(tee.kinds.values())} ({tee.kinds}), "
        f"pynmea2 parse or checksum failures: {len(tee.bad)}",
        f"- fixes in the bag: {len(fixes)}; gpsd TPV reports with a fix: {len(tpv)}, matched "
        f"to a sensor sample by time: {matched} ({with_motion} with the RMC/VTG motion; the others "
        "carry gpsd's own speed estimate from the positions, no track)",
        f"- largest difference gpsd - sensor sample: position {worst['position_m'] * 1e3:.3f} mm,"
        f" speed {worst['speed_mps'] * 1e3:.3f} mm/s, track {worst['track_deg']:.3f} deg (the "
        "roundings: GGA 1e-7 min = 0.19 mm and gpsd's 1e-9 deg = 0.11 mm; VTG 0.001 km/h, RMC "
        "0.001 kn and gpsd's 1 mm/s; course 0.01 deg)",
        f"- graph: {run.wall_time_s:.1f} s wall, exit codes {run.exit_codes}",
    ]
    report = ROOT / "runs" / "gpsd_check.md"
    report.parent.mkdir(exist_ok=True)
    report.with_suffix(".jsonl").write_text(out)  # what gpspipe -w printed
    report.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if matched and not tee.bad else 1


if __name__ == "__main__":
    raise SystemExit(main())
