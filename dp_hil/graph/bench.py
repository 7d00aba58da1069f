"""`dp-hil bench`: the graph against the middleware's limit, in one run, on one machine.

Method (paper scenario, 100 Hz stamps):
(a) the in-process loop (`simulate`), steps/s;
(b) the bare chain (`dp_hil.graph.bare_chain`): four processes of the graph's shape that do no
    math, lockstep, with each executor: steps/s and the round trip (plant's sample out ->
    its command back) p50/p99/max;
(c) the dp_hil graph in lockstep (`run_graph`) with each executor, with and without recording:
    steps/s (samples over the launcher's wall time of the run, bring-up excluded) and the loop
    latency;
(d) the dp_hil graph in realtime at 50, 100 and 200 Hz with recording, and 200 Hz without:
    loop latency p50/p99/max, deadline misses, samples; with SCHED_FIFO as `dp-hil run` gives
    the nodes (`--rt-priority`, default 10; 0 for normal scheduling);
ratios: (c) / (b) per executor, (d) p99 / (b)'s round trip p99 (same executor). Each part runs
after the previous one has stopped every process; nothing else should run meanwhile (a 2-core
machine: a busy core shows in every figure). `--quick`: fewer steps.
`--profile DIR`: also one lockstep run with recording whose nodes write their CPU time and
context switches (dp_hil.ros.process, $DP_HIL_PROFILE_DIR; with --cprofile also cProfile data):
the per-process table of where the time goes.
`--links`: instead, the link table of `--split netns` (dp_hil.graph.link): realtime runs across
the two namespaces per link setting and sensor-path QoS.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from dp_common.choices import Mode
from dp_common.params import EXECUTORS
from dp_hil.graph.bare_chain import ROLES
from dp_hil.graph.launcher import RunError, run_graph
from dp_hil.graph.processes import ros_environment
from dp_hil.ros.process import CPROFILE_ENV, PROFILE_DIR_ENV
from dp_hil.scenario.scenario import Scenario

RATES_HZ = (50.0, 100.0, 200.0)


def in_process(scn: Scenario, steps: int) -> dict[str, float]:
    from dp_hil.sim.closed_loop import simulate

    case = scn.with_timing(steps / scn.plant.rate_hz, None)
    started = time.perf_counter()
    simulate(case)
    wall = time.perf_counter() - started
    return {"steps": case.steps, "wall_s": wall, "steps_per_s": case.steps / wall}


def bare_chain(executor: str, steps: int, domain_id: int | None) -> dict[str, Any]:
    """The four bare processes (the plant last); the plant's JSON line."""
    env = ros_environment(domain_id)
    ns = f"/bare_{executor}_{os.getpid()}"
    procs = []
    try:
        for role in (*ROLES[1:], ROLES[0]):
            cmd = [sys.executable, "-m", "dp_hil.graph.bare_chain", role, "--executor", executor,
                   "--steps", str(steps), "--namespace", ns]  # fmt: skip
            procs.append(
                subprocess.Popen(
                    cmd,
                    env=env,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    text=True,
                    start_new_session=True,
                )
            )
        out, err = procs[-1].communicate(timeout=300)
        if procs[-1].returncode != 0 or not out.strip():
            raise RuntimeError(f"bare chain ({executor}) failed: {err.strip()[-500:]}")
        result: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
        return result
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in procs:
            try:
                p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.communicate()


def graph(
    scn: Scenario,
    mode: str,
    rate_hz: float,
    steps: int,
    record: bool,
    domain_id: int | None,
    rt_priority: int = 0,
    executor: str | None = None,
) -> dict[str, Any]:
    case = scn.with_timing(steps / rate_hz, rate_hz)
    with tempfile.TemporaryDirectory(prefix="dp_hil_bench_") as tmp:
        run = run_graph(
            case,
            mode,
            Path(tmp) / "run",
            domain_id,
            f"/bench_{os.getpid()}",
            progress=None,
            record=record,
            rt_priority=rt_priority,
            executor=executor,
        )
    g = run.metrics["graph"]
    keys = ("latency_p50_ms", "latency_p99_ms", "latency_max_ms", "deadline_misses", "samples",
            "late_latencies", "too_late_latencies")  # fmt: skip
    return {
        "mode": mode,
        "rate_hz": rate_hz,
        "record": record,
        "steps": case.steps,
        "wall_s": g["wall_time_s"],
        "steps_per_s": case.steps / g["wall_time_s"],
        "real_time_factor": g["real_time_factor"],
        **{k: g[k] for k in keys},
    }


def _say(log: Any, what: str) -> None:
    if log is not None:
        print(f"[bench] {what}", file=log, flush=True)


def bench(
    scn: Scenario,
    quick: bool,
    domain_id: int | None,
    log: Any = None,
    rt_priority: int = 10,
    profile_dir: Path | None = None,
    cprofile: bool = False,
) -> dict[str, Any]:
    steps = 500 if quick else 2000
    realtime_s = 5.0 if quick else 30.0
    _say(log, f"in-process loop, {steps} steps")
    out: dict[str, Any] = {
        "quick": quick,
        "rt_priority": rt_priority,
        "in_process": in_process(scn, steps),
    }
    out["bare_chain"] = {}
    for kind in EXECUTORS:
        _say(log, f"bare chain, {kind} executor, {steps} steps")
        out["bare_chain"][kind] = bare_chain(kind, steps, domain_id)
    out["lockstep"] = {}
    for kind in EXECUTORS:
        for record in (True, False):
            _say(log, f"dp_hil graph, {kind} executor, lockstep, {_rec(record)}")
            out["lockstep"][f"{kind}, {_rec(record)}"] = graph(
                scn, Mode.LOCKSTEP, 100.0, steps, record, domain_id, executor=kind
            )
    out["realtime"] = {}
    for rate, record in [*((r, True) for r in RATES_HZ), (RATES_HZ[-1], False)]:
        _say(log, f"dp_hil graph, realtime {rate:g} Hz, {realtime_s:g} s, {_rec(record)}")
        out["realtime"][f"{rate:g} Hz, {_rec(record)}"] = graph(
            scn, "realtime", rate, round(realtime_s * rate), record, domain_id, rt_priority
        )
    bare = out["bare_chain"]
    default = EXECUTORS[0]
    out["ratios"] = {
        **{
            f"lockstep {key} / bare chain ({key.split(',')[0]})": r["steps_per_s"]
            / bare[key.split(",")[0]]["steps_per_s"]
            for key, r in out["lockstep"].items()
        },
        "bare chain events / single": bare["events"]["steps_per_s"] / bare["single"]["steps_per_s"],
        **{
            f"realtime {key} p99 / bare round trip p99 ({default})": r["latency_p99_ms"]
            / bare[default]["round_trip_p99_ms"]
            for key, r in out["realtime"].items()
        },
    }
    if profile_dir is not None:
        _say(log, f"profile: lockstep with recording, {steps} steps, into {profile_dir}")
        out["profile"] = profile(scn, steps, domain_id, profile_dir, cprofile)
    return out


def _rec(record: bool) -> str:
    return "recording" if record else "no recording"


def profile(
    scn: Scenario, steps: int, domain_id: int | None, directory: Path, cprofile: bool
) -> dict[str, Any]:
    """One lockstep run with recording whose nodes report CPU time and context switches (and,
    cprofile, write cProfile data there): per process, per step."""
    directory.mkdir(parents=True, exist_ok=True)
    saved = {k: os.environ.get(k) for k in (PROFILE_DIR_ENV, CPROFILE_ENV)}
    os.environ[PROFILE_DIR_ENV] = str(directory.resolve())
    if cprofile:
        os.environ[CPROFILE_ENV] = "1"
    try:
        run = graph(scn, Mode.LOCKSTEP, 100.0, steps, True, domain_id)
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    rows = {}
    for path in sorted(directory.glob("*.usage.json")):
        u = json.loads(path.read_text())
        cpu = u["cpu_user_s"] + u["cpu_system_s"]
        rows[path.name.split(".")[0]] = {
            "cpu_ms_per_step": 1e3 * cpu / steps,
            "system_share": u["cpu_system_s"] / cpu if cpu else 0.0,
            "wakeups_per_step": u["voluntary_switches"] / steps,
            "preemptions_per_step": u["involuntary_switches"] / steps,
        }
    return {"run": run, "processes": rows}


def profile_table(result: dict[str, Any]) -> str:
    prof = result["profile"]
    run = prof["run"]
    lines = [
        f"Lockstep with recording, {run['steps']} steps, {run['steps_per_s']:.1f} steps/s "
        f"({1e3 / run['steps_per_s']:.2f} ms per step):",
        "",
        "| process | CPU ms/step | of it in the kernel | wake-ups/step | preemptions/step |",
        "|---|---|---|---|---|",
    ]
    total = 0.0
    for name, r in prof["processes"].items():
        total += r["cpu_ms_per_step"]
        lines.append(
            f"| {name} | {r['cpu_ms_per_step']:.3f} | {r['system_share']:.0%} | "
            f"{r['wakeups_per_step']:.1f} | {r['preemptions_per_step']:.1f} |"
        )
    lines.append(f"| all nodes | {total:.3f} | | | |")
    return "\n".join(lines)


def table(result: dict[str, Any]) -> str:
    f = "{:.1f}".format
    lines = [
        "| part | steps/s | RTF | latency p50 / p99 / max [ms] | misses / samples | "
        "late / too late |",
        "|---|---|---|---|---|---|",
        f"| (a) in-process loop | {f(result['in_process']['steps_per_s'])} | - | - | - | - |",
    ]
    for kind, r in result["bare_chain"].items():
        lines.append(
            f"| (b) bare chain, {kind} executor | {f(r['steps_per_s'])} | "
            f"{r['steps_per_s'] / 100:.2f} | {r['round_trip_p50_ms']:.2f} / "
            f"{r['round_trip_p99_ms']:.2f} / {r['round_trip_max_ms']:.2f} (round trip) | - | - |"
        )
    for key, r in result["lockstep"].items():
        lines.append(
            f"| (c) dp_hil lockstep, {key} | {f(r['steps_per_s'])} | "
            f"{r['real_time_factor']:.2f} | {r['latency_p50_ms']} / {r['latency_p99_ms']} / "
            f"{r['latency_max_ms']} | - | - |"
        )
    for rate, r in result["realtime"].items():
        lines.append(
            f"| (d) dp_hil realtime {rate} | - | {r['real_time_factor']:.2f} | "
            f"{r['latency_p50_ms']} / {r['latency_p99_ms']} / {r['latency_max_ms']} | "
            f"{r['deadline_misses']} / {r['samples']} | {r.get('late_latencies', '-')} / "
            f"{r.get('too_late_latencies', '-')} |"
        )
    lines.append("")
    lines += [f"- {k}: {v:.2f}" for k, v in result["ratios"].items()]
    if "profile" in result:
        lines += ["", profile_table(result)]
    return "\n".join(lines)


# the link table: one-way delay [ms] x loss, jitter 1 ms, per sensor-path QoS; a plain veth first
LINK_DELAYS_MS = (0.0, 2.0, 10.0)
LINK_LOSSES = (0.0, 0.01, 0.05)
LINK_JITTER_MS = 1.0


def link_table_runs(
    scn: Scenario,
    duration_s: float,
    rate_hz: float,
    domain_id: int | None,
    log: Any = None,
    rt_priority: int = 10,
) -> list[dict[str, Any]]:
    """Realtime runs across the two namespaces (--split netns), recording, per link setting and
    sensor-path QoS: loop latency, deadline misses, final and RMS position error, link counters.
    The wire keeps each direction's order, so a sample's burst of datagrams leaves behind its
    slowest draw (a crossing costs more than its set delay), and it is one Python process."""
    from dp_hil.graph.link import LinkSpec

    case = scn.with_timing(duration_s, rate_hz)
    settings: list[tuple[LinkSpec | None, str]] = [(None, "reliable")]
    for delay in LINK_DELAYS_MS:
        for loss in LINK_LOSSES:
            for qos in ("reliable", "best_effort"):
                settings.append((LinkSpec(delay, LINK_JITTER_MS, loss), qos))
    rows = []
    for link, qos in settings:
        label = "veth (no emulation)" if link is None else link.label()
        _say(log, f"--split netns, {label}, sensor path {qos}, {rate_hz:g} Hz, {duration_s:g} s")
        row: dict[str, Any] = {"link": label, "sensor_qos": qos}
        with tempfile.TemporaryDirectory(prefix="dp_hil_link_") as tmp:
            try:
                run = run_graph(
                    case,
                    "realtime",
                    Path(tmp) / "run",
                    domain_id,
                    f"/link_{os.getpid()}",
                    progress=None,
                    rt_priority=rt_priority,
                    split="netns",
                    link=link,
                    sensor_qos=qos,
                )
            except RunError as exc:
                row["error"] = str(exc).splitlines()[0]
                rows.append(row)
                continue
        g = run.metrics["graph"]
        counters = (g.get("split") or {}).get("link", {})
        row.update(
            {k: g[k] for k in ("latency_p50_ms", "latency_p99_ms", "deadline_misses", "samples")},
            periods=case.steps,
            final_position_error_m=run.metrics["final_position_error_m"],
            position_rms_m=run.metrics["position_rms_m"],
            dropped=sum(v for k, v in counters.items() if k.endswith("_dropped")),
            packets=sum(v for k, v in counters.items() if k.endswith("_sent")),
            emulated=bool(counters),
        )
        rows.append(row)
    return rows


def link_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| link | sensor path | latency p50 / p99 [ms] | deadline misses | final error [m] | "
        "RMS error [m] | packets dropped |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['link']} | {r['sensor_qos']} | failed: {r['error']} | | | | |")
            continue
        lines.append(
            f"| {r['link']} | {r['sensor_qos']} | {r['latency_p50_ms']} / {r['latency_p99_ms']} "
            f"| {r['deadline_misses']} / {r['periods']} | {r['final_position_error_m']:.4f} | "
            f"{r['position_rms_m']:.4f} | "
            + (f"{r['dropped']} / {r['packets']} |" if r.get("emulated") else "- (no wire) |")
        )
    return "\n".join(lines)
