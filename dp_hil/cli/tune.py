"""`dp-hil tune`: a control law's gains searched for the best trade-off between two or three
objectives over seeds (Optuna NSGA-II or TPE on the ensemble core, trials on Dask), the stability
conditions checked before anything is simulated; the front, the knee as a scenario `dp-hil run`
takes, and the knee against the scenario's own gains on held-out seeds
(dp_hil/campaign/tune.py)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from dp_hil.cli import options
from dp_hil.cli.common import interruptible

NAME = "tune"
HELP = "multi-objective tuning of a law's gains over seeds, stability conditions as constraints"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from dp_hil.campaign.tune import KNEE_WITHIN, OBJECTIVES, SAMPLERS, SPACES

    options.scenario(p, "a scenario file (its vessel, thrusters, sea), a vessel of the library, "
                     "or a campaign file: every scenario (and thrust_limits_N) of its grid is a "
                     "sea each trial runs")  # fmt: skip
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
    p.add_argument("--thrust-limits", default=None, metavar="N,N,...",
                   help="every thruster's limit [N], the vessel's and the allocator's alike "
                   "(as a campaign's thrust_limits_N), e.g. 1,1,1.5")  # fmt: skip
    p.add_argument("--gains", default="", help="search only these gains (e.g. K1,K2)")
    p.add_argument("--range", action="append", default=[], metavar="GAIN=LOW:HIGH",
                   help="a gain's search range (log-uniform), repeatable")  # fmt: skip
    p.add_argument(
        "--min-damping",
        type=options.number(0.0),
        default=0.1,
        help="least damping ratio of every pole of the linearised sampled loop (0.1)",
    )
    p.add_argument("--knee-within", type=options.number(1.0), default=KNEE_WITHIN,
                   help="the knee is of the front's part whose first objective is within this "
                   f"factor of its best ({KNEE_WITHIN:g}; a front's end that lost the station "
                   "is no knee)")  # fmt: skip
    p.add_argument("--sampler", choices=SAMPLERS, default="nsga2", help="nsga2 (default) or tpe")
    p.add_argument("--seed", type=options.count(0), default=1, help="the sampler's seed (1)")
    p.add_argument("--start", choices=("own", "none"), default="own",
                   help="own (default): trial 0 is the scenario's own gains, clipped to the "
                   "box, so the front is never worse than the hand-tuned design on the search "
                   "seeds; none: every trial the sampler's")  # fmt: skip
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


def numbers(text: str, what: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"{what} {text!r}: expected numbers, comma-separated") from None


def seas_of(path: str) -> tuple[dict[str, dict[str, Any]], str]:
    """The seas a study tunes on: a scenario's (or a vessel's) one, or each scenario and
    thrust_limits_N of a campaign's grid (label -> data, its cells of the first label of any
    other axis: --law chooses the law, --seeds the seeds; said on stderr)."""
    import yaml

    from dp_hil.campaign.spec import load_campaign
    from dp_hil.scenario.scenario import vessel_or_scenario_data

    p = Path(path)
    spec = yaml.safe_load(p.read_text()) if p.is_file() else None
    if not (isinstance(spec, dict) and "axes" in spec):
        data, name = vessel_or_scenario_data(path)
        return {name: data}, name
    campaign = load_campaign(p)
    varied = [a for a in ("scenario", "thrust_limits_N") if len(campaign.axes.get(a, [])) > 1]
    seas: dict[str, dict[str, Any]] = {}
    for cell in campaign.cells:
        label = "/".join(cell.labels[a] for a in varied) or cell.labels["scenario"]
        if label not in seas:
            seas[label] = {k: v for k, v in cell.data.items() if k != "name"}
    others = [a for a in campaign.axes if a not in ("scenario", "thrust_limits_N", "seed")]
    said = [f"seas {', '.join(seas)}"]
    if others:
        firsts = ", ".join(f"{a} {campaign.axes[a][0]}" for a in others)
        said.append(f"of the axes {', '.join(others)} the first label ({firsts}) under --law")
    if "seed" in campaign.axes:
        said.append("its seeds unused (--seeds and --held-out choose them)")
    print(f"[tune] {p}: {'; '.join(said)}", file=sys.stderr)
    return seas, campaign.name


def main(args: argparse.Namespace) -> int:
    from dp_hil.campaign import tune_report
    from dp_hil.campaign.tune import tuned_data

    tuning, name = _tuning(args)
    if args.trials < 1:
        raise ValueError(f"--trials: a budget of at least 1 trial, got {args.trials}")
    tuning.probe()  # a box without a feasible candidate: refused before any trial
    out = args.out or Path("runs") / "tune" / f"{name}-{args.law}"
    started = time.monotonic()
    try:
        with interruptible() as asked:
            found = _search(args, tuning, out, started, asked.check)
    except KeyboardInterrupt:
        print(
            f"\ntune interrupted: {_told(out)} of {args.trials} trials stored in "
            f"{out / 'study.db'}; the same command resumes (a batch cut in the middle is run "
            "again: the same trials as if never stopped)",
            file=sys.stderr,
        )
        return 130
    wall = time.monotonic() - started
    seas, duration = tuning.seas, tuning.data.get("duration_s", "?")
    header = [
        f"# dp-hil tune {name}: {args.law}, objectives {', '.join(tuning.objectives)}",
        "",
        f"- {args.trials} trials, {args.sampler} (seed {args.seed}), {found.batch} at a time on "
        f"{found.workers} workers: {wall:.0f} s wall",
        f"- each trial: {args.seeds} seeds of {duration} s; the knee and the "
        f"scenario's own gains then on {args.held_out} held-out seeds",
        f"- seas: {', '.join(seas)}" if len(seas) > 1 else f"- scenario: {name}",
        "- the knee's scenario"
        + "".join(f" {out / tune_report.knee_file(s, len(seas))}" for s in seas)
        + " (`dp-hil run` takes it)",
    ]
    knee_data = tuned_data(tuning, found.best.params, f"{name}-{args.law}-knee")
    text = tune_report.write(
        out, found.study, found.pareto, found.best, tuning, found.counts, found.held, knee_data,
        header,
    )  # fmt: skip
    print(text)
    print(f"front {out / 'front.png'}, report {out / 'tune.md'}", file=sys.stderr)
    return 0


def _tuning(args: argparse.Namespace) -> tuple[Any, str]:
    """The Tuning the arguments ask for (its seas with --thrust-limits, --duration, --rate-hz
    applied), and the study's name."""
    from dp_hil.campaign.spec import with_thrust_limits
    from dp_hil.campaign.tune import Tuning

    seas, name = seas_of(args.scenario)
    for label, data in seas.items():
        if args.thrust_limits is not None:
            seas[label] = data = with_thrust_limits(
                data, numbers(args.thrust_limits, "--thrust-limits"), "--thrust-limits"
            )
        if args.duration is not None:
            data["duration_s"] = args.duration
        if args.rate_hz is not None:
            data["rate_hz"] = args.rate_hz
    first, n = args.first_seed, args.seeds
    tuning = Tuning(
        seas, args.law, tuple(o.strip() for o in args.objectives.split(",") if o.strip()),
        tuple(range(first, first + n)), tuple(range(first + n, first + n + args.held_out)),
        tuple(g.strip() for g in args.gains.split(",") if g.strip()), ranges(args.range),
        args.min_damping,
    )  # fmt: skip
    return tuning, name


def _search(
    args: argparse.Namespace, tuning: Any, out: Path, started: float, check: Callable[[], None]
) -> Any:
    """The study on the cluster, its front and knee, and the knee and the scenario's own gains
    on the held-out seeds; the cluster closed however it ends. check(): after each batch, raises
    KeyboardInterrupt if a stop was asked (its first may have been swallowed)."""
    from types import SimpleNamespace

    from dp_hil.campaign.runner import client_for, close_client
    from dp_hil.campaign.tune import front, held_out, knee, on_dask, tune

    client = client_for(args.scheduler, args.workers, args.connect_timeout, args.dashboard)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        batch = args.batch or 2 * workers
        study, counts = tune(
            tuning, args.trials, out, on_dask(client), args.seed, args.sampler, batch,
            on_batch=_progress(args.trials, started, tuning.objectives, check),
            start=args.start == "own",
        )  # fmt: skip
        pareto = front(study)
        best = knee(pareto, args.knee_within)
        held = held_out(tuning, {"knee": best.params, "scenario's own": None}, on_dask(client))
    finally:
        close_client(client)
    return SimpleNamespace(
        study=study, counts=counts, pareto=pareto, best=best, held=held, batch=batch,
        workers=workers,
    )  # fmt: skip


def _told(out: Path) -> int:
    """How many trials the study in `out` has finished (0 if it has none yet)."""
    import optuna

    if not (out / "study.db").exists():  # stopped before the first trial
        return 0
    storage = f"sqlite:///{out / 'study.db'}"
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)
    return sum(
        len(optuna.load_study(study_name=s.study_name, storage=storage).get_trials(states=finished))
        for s in optuna.get_all_study_summaries(storage)
    )


def _progress(
    trials: int, started: float, objectives: tuple[str, ...], check: Callable[[], None]
) -> Any:
    """After each batch, a line: trials done of the budget, simulated / asked again / refused,
    and the current front's span of each objective; then check() (a stop asked ends it)."""
    from dp_hil.campaign.tune import OBJECTIVES

    def say(study: Any, counts: Any) -> None:
        done = len([t for t in study.trials if t.state.is_finished()])
        best = study.best_trials
        spans = []
        for i, name in enumerate(objectives):
            _, unit, scale = OBJECTIVES[name]
            values = [scale * t.values[i] for t in best]
            if values:
                spans.append(f"{name} {min(values):.4g}-{max(values):.4g} {unit}")
        bar = "#" * (20 * done // trials) + "." * (20 - 20 * done // trials)
        print(
            f"[tune] [{bar}] {done}/{trials}: {counts.simulated} simulated, "
            f"{counts.repeated} asked again, {counts.infeasible} refused; front of {len(best)}"
            + (f" ({', '.join(spans)})" if spans else "")
            + f"; {time.monotonic() - started:.0f} s",
            file=sys.stderr,
            flush=True,
        )
        check()

    return say
