"""Campaign cells, run where Dask puts them: parameters in, metrics (or the error) out; one cell
(`run_cell`) or a batch of cells that share their structure, through the ensemble loop
(`run_batch`).

Module-level and picklable by reference, so a worker started anywhere with dp_hil installed
runs exactly this code.
"""

from __future__ import annotations

import time
import traceback
from typing import Any


def run_cell(name: str, params: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The in-process loop on the cell's parameters; never raises: a failure is a result."""
    started = time.perf_counter()
    try:
        from dp_hil.scenario.scenario import scenario_from_params
        from dp_hil.sim.closed_loop import simulate
        from dp_hil.sim.metrics import compute_metrics

        scn = scenario_from_params(name, params)
        metrics = compute_metrics(simulate(scn), scn.eta_d)
        seconds = time.perf_counter() - started
        return {"ok": True, "metrics": metrics, "seconds": seconds, "provenance": _provenance()}
    except Exception as exc:
        return {
            "ok": False,
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=5),
            "seconds": time.perf_counter() - started,
        }


def run_batch(cells: list[tuple[str, dict[str, dict[str, Any]]]]) -> list[dict[str, Any]]:
    """The cells through the ensemble loop (`dp_hil.sim.ensemble`), one result per cell; never
    raises: if the batch fails (a cell that raises, members that cannot share a batch) the
    cells run one by one, so a failure is that cell's own."""
    started = time.perf_counter()
    try:
        from dp_hil.scenario.scenario import scenario_from_params
        from dp_hil.sim.ensemble import simulate_ensemble
        from dp_hil.sim.metrics import compute_metrics

        scenarios = [scenario_from_params(name, params) for name, params in cells]
        runs = simulate_ensemble(scenarios)
        metrics = [compute_metrics(run, s.eta_d) for run, s in zip(runs, scenarios, strict=True)]
    except Exception:
        return [run_cell(name, params) for name, params in cells]
    seconds = (time.perf_counter() - started) / len(cells)
    made = _provenance()
    return [
        {"ok": True, "metrics": m, "seconds": seconds, "batch": len(cells), "provenance": made}
        for m in metrics
    ]


def _provenance() -> dict[str, Any]:
    """Where this worker computed a result (dp_hil/provenance.py; its argv is the worker's)."""
    from dp_hil.provenance import collect

    made = collect("in_process")
    del made["argv"]
    return made
