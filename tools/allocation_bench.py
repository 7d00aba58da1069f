"""Per-sample solve time of the constrained allocation (dp_allocation/layout.py), printed.

    .venv/bin/python tools/allocation_bench.py

CSAD's six azimuths (config/vessels/csad.yaml) at 100 Hz: the demands of a 60 s station-keeping
run in process (config/scenarios/csad_calm.yaml at 100 Hz), each solved from the thrusters' state
the plant reached, one sample after another; then the same demands for a batch of 256 vessels
per sample (the ensemble solves member by member). Prints p50 / p99 / max per solve, the
solver's iterations, and the time per batched sample.
"""

from __future__ import annotations

import time

import numpy as np

from dp_allocation.layout import ThrusterState, allocate_layout
from dp_hil.scenario.scenario import load_scenario
from dp_hil.sim.closed_loop import simulate


def main() -> None:
    scn = load_scenario("config/scenarios/csad_calm.yaml").with_timing(
        duration_s=60.0, rate_hz=100.0
    )
    tr = simulate(scn)
    cfg = scn.allocator.config
    dt = scn.dt
    now = ThrusterState.initial(cfg.thrusters)
    times, iterations = [], []
    for tau in tr.tau_cmd:
        start = time.perf_counter()
        out = allocate_layout(cfg, tau, now, dt)
        times.append(time.perf_counter() - start)
        iterations.append(out.iterations)
        now = ThrusterState(out.thrust, out.angle, now.available)
    us = np.array(times) * 1e6
    print(f"CSAD, six azimuths, {len(us)} samples at 100 Hz ({cfg.method}):")
    print(
        f"  per solve: p50 {np.percentile(us, 50):.0f} us, p99 {np.percentile(us, 99):.0f} us, "
        f"max {us.max():.0f} us ({100 * np.percentile(us, 99) * 1e-6 / dt:.1f} % of the period at "
        f"p99); solver iterations p50 {np.percentile(iterations, 50):.0f}, max {max(iterations)}"
    )
    batch = 256
    rows = tr.tau_cmd[::100][:20]  # 20 samples, each for 256 vessels
    start = time.perf_counter()
    for tau in rows:
        for _ in range(batch):
            allocate_layout(cfg, tau, now, dt)
    per_sample = (time.perf_counter() - start) / len(rows)
    print(
        f"  a batch of {batch}: {per_sample * 1e3:.1f} ms per sample "
        f"({batch / per_sample:.0f} vessel-allocations/s)"
    )


if __name__ == "__main__":
    main()
