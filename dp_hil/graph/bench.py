"""`dp-hil bench`: the graph against the middleware's limit, in one run, on one machine.

Method (paper scenario, 100 Hz stamps):
(a) the in-process loop (`simulate`), steps/s;
(b) the bare chain (`dp_hil.graph.bare_chain`): four processes of the graph's shape that do no
    math, lockstep, with each executor: steps/s and the round trip (plant's sample out ->
    its command back) p50/p99/max;
(c) the dp_hil graph in lockstep (`run_graph`), with and without recording: steps/s (samples
    over the launcher's wall time of the run, bring-up excluded) and the loop latency;
(d) the dp_hil graph in realtime at 50, 100 and 200 Hz with recording: loop latency p50/p99/
    max, deadline misses, samples; with SCHED_FIFO as `dp-hil run` gives the nodes
    (`--rt-priority`, default 10; 0 for normal scheduling: here 298 misses in 3000 at 100 Hz
    against 7 with it);
ratios: (c) / (b) per executor the graph uses (SingleThreadedExecutor), (d) p99 / (b)'s round
trip p99. Each part runs after the previous one has stopped every process; nothing else should
run meanwhile (a 2-core machine: a busy core shows in every figure). `--quick`: fewer steps.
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

from dp_hil.graph.bare_chain import EXECUTORS, ROLES
from dp_hil.graph.launcher import ros_environment, run_graph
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
        )
    g = run.metrics["graph"]
    keys = ("latency_p50_ms", "latency_p99_ms", "latency_max_ms", "deadline_misses", "samples")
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


def bench(
    scn: Scenario, quick: bool, domain_id: int | None, log: Any = None, rt_priority: int = 10
) -> dict[str, Any]:
    steps = 500 if quick else 2000
    realtime_s = 5.0 if quick else 30.0

    def say(what: str) -> None:
        if log is not None:
            print(f"[bench] {what}", file=log, flush=True)

    say(f"in-process loop, {steps} steps")
    out: dict[str, Any] = {
        "quick": quick,
        "rt_priority": rt_priority,
        "in_process": in_process(scn, steps),
    }
    out["bare_chain"] = {}
    for kind in EXECUTORS:
        say(f"bare chain, {kind} executor, {steps} steps")
        out["bare_chain"][kind] = bare_chain(kind, steps, domain_id)
    out["lockstep"] = {}
    for record in (True, False):
        say(f"dp_hil graph, lockstep, {'with' if record else 'without'} recording")
        key = "recording" if record else "no_recording"
        out["lockstep"][key] = graph(scn, "lockstep", 100.0, steps, record, domain_id)
    out["realtime"] = {}
    for rate in RATES_HZ:
        say(f"dp_hil graph, realtime {rate:g} Hz, {realtime_s:g} s, recording")
        out["realtime"][f"{rate:g}"] = graph(
            scn, "realtime", rate, round(realtime_s * rate), True, domain_id, rt_priority
        )
    single = out["bare_chain"]["single"]
    out["ratios"] = {
        "lockstep_recording_over_bare_single": out["lockstep"]["recording"]["steps_per_s"]
        / single["steps_per_s"],
        "lockstep_no_recording_over_bare_single": out["lockstep"]["no_recording"]["steps_per_s"]
        / single["steps_per_s"],
        "bare_events_over_bare_single": out["bare_chain"]["events"]["steps_per_s"]
        / single["steps_per_s"],
        **{
            f"realtime_{rate}_p99_over_bare_round_trip_p99": r["latency_p99_ms"]
            / single["round_trip_p99_ms"]
            for rate, r in out["realtime"].items()
        },
    }
    return out


def table(result: dict[str, Any]) -> str:
    f = "{:.1f}".format
    lines = [
        "| part | steps/s | RTF | latency p50 / p99 / max [ms] | misses / samples |",
        "|---|---|---|---|---|",
        f"| (a) in-process loop | {f(result['in_process']['steps_per_s'])} | - | - | - |",
    ]
    for kind, r in result["bare_chain"].items():
        lines.append(
            f"| (b) bare chain, {kind} executor | {f(r['steps_per_s'])} | "
            f"{r['steps_per_s'] / 100:.2f} | {r['round_trip_p50_ms']:.2f} / "
            f"{r['round_trip_p99_ms']:.2f} / {r['round_trip_max_ms']:.2f} (round trip) | - |"
        )
    for key, r in result["lockstep"].items():
        lines.append(
            f"| (c) dp_hil lockstep, {key.replace('_', ' ')} | {f(r['steps_per_s'])} | "
            f"{r['real_time_factor']:.2f} | {r['latency_p50_ms']} / {r['latency_p99_ms']} / "
            f"{r['latency_max_ms']} | - |"
        )
    for rate, r in result["realtime"].items():
        lines.append(
            f"| (d) dp_hil realtime {rate} Hz, recording | - | {r['real_time_factor']:.2f} | "
            f"{r['latency_p50_ms']} / {r['latency_p99_ms']} / {r['latency_max_ms']} | "
            f"{r['deadline_misses']} / {r['samples']} |"
        )
    lines.append("")
    lines += [f"- {k}: {v:.2f}" for k, v in result["ratios"].items()]
    return "\n".join(lines)
