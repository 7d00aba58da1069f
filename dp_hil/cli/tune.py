"""`dp-hil tune`: a control law's gains searched for the best trade-off between two or three
objectives over seeds (Optuna NSGA-II or TPE on the ensemble core, trials on Dask), the stability
conditions checked before anything is simulated; the front, the knee as a scenario `dp-hil run`
takes, and the knee against the scenario's own gains on held-out seeds
(dp_hil/campaign/tune.py)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from dp_hil.cli import options

NAME = "tune"
HELP = "multi-objective tuning of a law's gains over seeds, stability conditions as constraints"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from dp_hil.campaign.tune import OBJECTIVES, SAMPLERS, SPACES

    options.scenario(p, "a scenario file (its vessel, thrusters, sea) or a vessel of the library")
    p.add_argument("--law", choices=list(SPACES), default="backstepping",
                   help="backstepping (+ the observer's K0) or pid (backstepping)")  # fmt: skip
    p.add_argument("--objectives", default="position_rms,thrust_variation",
                   help=f"2 or 3 of {', '.join(OBJECTIVES)}, comma-separated, each minimised "
                   "(default position_rms,thrust_variation)")  # fmt: skip
    p.add_argument("--trials", type=int, default=48, help="the budget of trials (48)")
    p.add_argument("--seeds", type=options.count(1), default=4, help="search seeds per trial (4)")
    p.add_argument("--held-out", type=options.count(1), default=8,
                   help="seeds the search never sees, for the knee's result (8)")  # fmt: skip
    p.add_argument("--first-seed", type=options.count(0), default=1, help="seeds from here (1)")
    p.add_argument("--gains", default="", help="search only these gains (e.g. K1,K2)")
    p.add_argument("--range", action="append", default=[], metavar="GAIN=LOW:HIGH",
                   help="a gain's search range (log-uniform), repeatable")  # fmt: skip
    p.add_argument(
        "--min-damping",
        type=options.number(0.0),
        default=0.1,
        help="least damping ratio of every pole of the linearised sampled loop (0.1)",
    )
    p.add_argument("--sampler", choices=SAMPLERS, default="nsga2", help="nsga2 (default) or tpe")
    p.add_argument("--seed", type=options.count(0), default=1, help="the sampler's seed (1)")
    p.add_argument("--batch", type=options.count(1), default=None,
                   help="trials asked at a time, in parallel (default 2 per worker)")  # fmt: skip
    options.timing(p, "each run's duration_s [s] (default the scenario's)")
    options.dask(p)
    options.output(p, "study.db, front.png, front.json, knee.yaml, tune.md "
                   "(default runs/tune/<name>-<law>)")  # fmt: skip


def ranges(items: list[str]) -> dict[str, tuple[float, float]]:
    out = {}
    for item in items:
        key, _, span = item.partition("=")
        low, _, high = span.partition(":")
        try:
            out[key.strip()] = (float(low), float(high))
        except ValueError:
            raise ValueError(f"--range {item!r}: expected GAIN=LOW:HIGH") from None
    return out


def main(args: argparse.Namespace) -> int:
    from dp_hil.campaign import tune_report
    from dp_hil.campaign.runner import client_for, close_client
    from dp_hil.campaign.tune import Tuning, front, held_out, knee, on_dask, tune, tuned_data
    from dp_hil.scenario.scenario import vessel_or_scenario_data

    data, name = vessel_or_scenario_data(args.scenario)
    if args.duration is not None:
        data["duration_s"] = args.duration
    if args.rate_hz is not None:
        data["rate_hz"] = args.rate_hz
    first, n = args.first_seed, args.seeds
    tuning = Tuning(
        data, args.law, tuple(o.strip() for o in args.objectives.split(",") if o.strip()),
        tuple(range(first, first + n)), tuple(range(first + n, first + n + args.held_out)),
        tuple(g.strip() for g in args.gains.split(",") if g.strip()), ranges(args.range),
        args.min_damping,
    )  # fmt: skip
    if args.trials < 1:
        raise ValueError(f"--trials: a budget of at least 1 trial, got {args.trials}")
    tuning.probe()  # a box without a feasible candidate: refused before any trial
    out = args.out or Path("runs") / "tune" / f"{name}-{args.law}"
    started = time.monotonic()
    client = client_for(args.scheduler, args.workers, args.connect_timeout, args.dashboard)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        batch = args.batch or 2 * workers
        study, counts = tune(
            tuning, args.trials, out, on_dask(client), args.seed, args.sampler, batch,
            on_batch=_progress(args.trials, started),
        )  # fmt: skip
        pareto = front(study)
        best = knee(pareto)
        held = held_out(tuning, {"knee": best.params, "scenario's own": None}, on_dask(client))
    finally:
        close_client(client)
    wall = time.monotonic() - started
    header = [
        f"# dp-hil tune {name}: {args.law}, objectives {', '.join(tuning.objectives)}",
        "",
        f"- {args.trials} trials, {args.sampler} (seed {args.seed}), {batch} at a time on "
        f"{workers} workers: {wall:.0f} s wall",
        f"- each trial: {n} seeds of {data.get('duration_s', '?')} s; the knee and the "
        f"scenario's own gains then on {args.held_out} held-out seeds",
        f"- the knee's scenario: {out / 'knee.yaml'} (`dp-hil run {out / 'knee.yaml'}`)",
    ]
    knee_data = tuned_data(tuning, best.params, f"{name}-{args.law}-knee")
    text = tune_report.write(out, study, pareto, best, tuning, counts, held, knee_data, header)
    print(text)
    print(f"front {out / 'front.png'}, report {out / 'tune.md'}", file=sys.stderr)
    return 0


def _progress(trials: int, started: float) -> Any:
    def say(study: Any, counts: Any) -> None:
        done = len([t for t in study.trials if t.state.is_finished()])
        size = len(study.best_trials)
        print(
            f"[tune] {done}/{trials} trials: {counts.simulated} simulated, {counts.infeasible} "
            f"refused; front of {size}; {time.monotonic() - started:.0f} s",
            file=sys.stderr,
            flush=True,
        )

    return say
