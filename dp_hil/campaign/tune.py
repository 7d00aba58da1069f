"""Tuning with guarantees (`dp-hil tune`): a control law's gains searched for the best trade-off
between two or three objectives over a batch of seeds, the stability conditions as hard
constraints checked before anything is simulated.

A candidate is a value per DOF (surge, sway, yaw) of each gain of the law's space (`SPACES`):
backstepping + observer K1, K2 (eq 12-15) and the observer's K0 (eq 7-8); PID its bandwidth
omega (the triple-pole design of dp_control/pid.py); with measured sensors, for either law, the
passive observer's bandwidth too (one value). It is built through the nodes' contracts
first, so the paper's conditions (eq 11: lambda_min(K0) above its bound; eq 18-19: K1 > I/2,
K2 > I, K0 > I, scaled to the vessel; the observer within the sample rate), PID's (positive
omega above d / 3m, or kd < 0) and both laws' sampled-loop stability (dp_control/sampling.py)
refuse it by name, and then the damping bound: every pole of the linearised sampled closed loop
damped at least `min_damping` (0.1). Such a candidate is told to the optimiser as failed,
never simulated, and counted. A feasible one runs on the ensemble core (one batch of its seas
on its seeds: each the scenario's environment seed) and its objectives are the means over them;
one the sampler asks for again is told its stored values, not simulated again.

Optuna (NSGA-II, or TPE) keeps the study in <out>/study.db (SQLite), so an interrupted study
resumes. Trials are asked `batch` at a time (the parallel work, on Dask), told in the order they
were asked, and every batch's sampler is seeded from (seed, batch number): the same seed and
batch give the same trials whether the study ran at once or was interrupted between batches.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dp_hil.scenario.scenario import merged, scenario_from_dict

# objective name -> (metric of dp_hil.sim.metrics, unit, scale for the report)
OBJECTIVES: dict[str, tuple[str, str, float]] = {
    "position_rms": ("position_rms_m", "mm", 1e3),
    "heading_rms": ("heading_rms_deg", "deg", 1.0),
    "thrust_variation": ("thrust_variation_rms_N", "N", 1.0),
    "thrust_energy": ("thrust_energy", "N^2 s", 1.0),
}
DOFS = ("surge", "sway", "yaw")
SAMPLERS = ("nsga2", "tpe")
KNEE_WITHIN = 3.0  # the knee: of the front's part within 3 x the best first objective
KNEE_RESOLUTION = math.log(1.01)  # on the knee's log scale: objectives within 1 % are alike
Cells = list[tuple[str, dict[str, dict[str, Any]]]]  # (name, node parameters) per run
Evaluate = Callable[[list[Cells]], list[list[dict[str, Any]]]]  # each job's results, in order


@dataclass(frozen=True)
class Gain:
    """One gain searched per DOF: where it goes in the scenario data (section, key), its range
    (log-uniform), for CyberShip II; `powers` (per DOF, or one) of the vessel's reference
    scale r (its length over CyberShip II's) carry the range to any vessel by Froude
    similarity (a rate x r^-0.5, a force per speed x r^2.5, a moment per yaw rate x r^4.5;
    dp_common/similarity.py); None: the range as it is, on every vessel."""

    section: str
    key: str
    low: float
    high: float
    per_dof: bool = True  # else one value (e.g. the estimator's bandwidth)
    powers: tuple[float, ...] | None = None

    def names(self) -> list[str]:
        return [f"{self.key}.{dof}" for dof in DOFS] if self.per_dof else [self.key]


@dataclass(frozen=True)
class Law:
    """A law to tune: the scenario keys that choose it, the gains searched."""

    choose: Mapping[str, Any]
    gains: tuple[Gain, ...]


# The passive observer's bandwidth (dp_observer/estimator.py), searched beside either law's
# gains when the scenario measures its sensors (with ideal ones there is no estimator)
RATE, DAMPING = (-0.5, -0.5, -0.5), (2.5, 2.5, 4.5)
ESTIMATOR = Gain("estimator", "bandwidth_rad_s", 0.2, 3.0, per_dof=False, powers=(-0.5,))
SPACES: dict[str, Law] = {
    "backstepping": Law(
        {"control_law": "backstepping", "observer": "nonlinear"},
        (
            # from a little below the bounds of eq 18-19 (K0 > I, K1 > I/2, K2 > I): the search
            # sees where they refuse without spending most of its budget there
            Gain("gains", "K0", 0.8, 50.0, powers=RATE),
            Gain("gains", "K1", 0.4, 20.0, powers=RATE),
            Gain("gains", "K2", 0.8, 50.0, powers=DAMPING),
            ESTIMATOR,
        ),
    ),
    # PID's bandwidth as it is: its range spans full-scale to model-scale bandwidths, and its
    # low end is raised to the hull's own damping per DOF anyway (Tuning.bounds)
    "pid": Law(
        {"control_law": "pid", "observer": "none"}, (Gain("pid", "omega", 0.02, 2.0), ESTIMATOR)
    ),
}


def measured(data: Mapping[str, Any]) -> bool:
    """Whether a scenario's control side gets measured sensors (and so runs the estimator)."""
    sensors = data.get("sensors", "ideal")
    return isinstance(sensors, Mapping) and not sensors.get("ideal", False)


@dataclass(frozen=True)
class Tuning:
    """What a study searches: the base scenario data of each sea (label -> data; a trial runs
    every sea on every seed, its objectives the means over all), the law, the objectives (2 or 3,
    each minimised), the seeds of the search and the held-out ones."""

    seas: Mapping[str, Mapping[str, Any]]
    law: str
    objectives: tuple[str, ...]
    seeds: tuple[int, ...]
    held_out: tuple[int, ...]
    gains: tuple[str, ...] = ()  # a subset of the law's gains by key (default all)
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)  # key -> low, high
    min_damping: float = 0.1  # of every pole of the linearised sampled loop, both laws

    def __post_init__(self) -> None:
        if self.law not in SPACES:
            raise ValueError(f"unknown law {self.law!r}; laws: {list(SPACES)}")
        bad = [o for o in self.objectives if o not in OBJECTIVES]
        if bad:
            raise ValueError(f"unknown objective {bad[0]!r}; objectives: {list(OBJECTIVES)}")
        if not 2 <= len(self.objectives) <= 3 or len(set(self.objectives)) != len(self.objectives):
            raise ValueError(f"choose 2 or 3 different objectives, got {list(self.objectives)}")
        known = [g.key for g in SPACES[self.law].gains]
        unknown = [g for g in self.gains if g not in known]
        if unknown:
            raise ValueError(f"unknown gain {unknown[0]!r} of {self.law}; its gains: {known}")
        for key, (low, high) in self.ranges.items():
            if key not in known:
                raise ValueError(f"unknown gain {key!r} of {self.law}; its gains: {known}")
            if not 0.0 < low < high < math.inf:
                raise ValueError(f"{key}: need 0 < LOW < HIGH, got {low:g}:{high:g}")
        if not self.seas:
            raise ValueError("at least one scenario to tune on")
        if not self.seeds:
            raise ValueError("at least one seed to search on")
        if set(self.seeds) & set(self.held_out):
            raise ValueError("the held-out seeds must be others than the search's")

    @property
    def data(self) -> Mapping[str, Any]:
        """The first sea's scenario data."""
        return next(iter(self.seas.values()))

    @property
    def space(self) -> tuple[Gain, ...]:
        chosen = [
            g
            for g in SPACES[self.law].gains
            if (not self.gains or g.key in self.gains)
            and (g is not ESTIMATOR or all(measured(d) for d in self.seas.values()))
        ]
        return tuple(  # a range given by hand is taken as it is, on any vessel
            dataclasses.replace(g, low=self.ranges[g.key][0], high=self.ranges[g.key][1],
                                powers=None) if g.key in self.ranges else g
            for g in chosen
        )  # fmt: skip

    @functools.cached_property
    def bounds(self) -> dict[str, tuple[float, float]]:
        """Each searched parameter's range (log-uniform): its gain's box, the low end raised per
        DOF to a closed-form bound of the law where it states one, with a 2 % margin (PID's
        omega > d / (3 m) of the model, the largest over the seas): no trial is spent where the
        contract refuses by a formula. A box wholly below the bound keeps its own range (and
        is refused by the probe)."""
        floors = self._floors()
        r = self.reference_scale
        out = {}
        for g in self.space:
            for i, name in enumerate(g.names()):
                scale = 1.0 if g.powers is None else r ** g.powers[i]
                box = (g.low * scale, g.high * scale)
                low = max(box[0], floors[g.key][i]) if g.per_dof and g.key in floors else box[0]
                out[name] = (low, box[1]) if low < box[1] else box
        return out

    @functools.cached_property
    def reference_scale(self) -> float:
        """The vessel's r against CyberShip II (gains.reference_scale, set from a vessel of the
        library; 1 for CyberShip II), of the first sea (the seas of a campaign share a vessel)."""
        from dp_hil.scenario.scenario import CONTRACTS, scenario_parameters

        try:
            params = scenario_parameters(self.candidate_data(None, 0))
            r = float(
                CONTRACTS["controller"].values(params.get("controller"))["gains.reference_scale"]
            )
        except (ValueError, KeyError):
            return 1.0  # the contract says what is wrong, candidate by candidate
        return r if math.isfinite(r) and r > 0.0 else 1.0

    def _floors(self) -> dict[str, list[float]]:
        if self.law != "pid":
            return {}
        import numpy as np

        from dp_common.validation import matrix3
        from dp_hil.scenario.scenario import CONTRACTS, PID_DAMPING_MARGIN, scenario_parameters

        floor = np.zeros(3)
        for sea in self.seas:  # the controller's model as its parameters give it (not built:
            # the scenario's own gains need not hold the bound)
            try:
                params = scenario_parameters(self.candidate_data(None, 0, sea))
                values = CONTRACTS["controller"].values(params.get("controller"))
                m = np.diag(matrix3("vessel.M", values["vessel.M"]))
                d = np.diag(matrix3("vessel.D", values["vessel.D"]))
            except (ValueError, KeyError):
                return {}  # the contract says what is wrong, candidate by candidate
            floor = np.maximum(floor, PID_DAMPING_MARGIN * d / (3.0 * m))
        return {"omega": [float(f) for f in floor]}

    def probe(self) -> None:
        """ValueError when the box holds no feasible candidate that a probe finds: every gain at
        its low end, its geometric middle and its high end (the conditions bound each gain from
        below, PID's bandwidth also from above)."""
        reasons = []
        for where in (0.0, 0.5, 1.0):
            values = {
                name: low ** (1.0 - where) * high**where
                for name, (low, high) in self.bounds.items()
            }
            reason = self.infeasible(values)
            if reason is None:
                return
            reasons.append(reason)
        raise ValueError(f"the search space holds no feasible candidate: {reasons[-1]}")

    def own(self) -> dict[str, float] | None:
        """The scenario's own gains (as hand-tuned) as a candidate of the box, each clipped to
        its range (on a vessel the ranges were carried to, the derived gains are inside them),
        a matrix gain by its diagonal (the search is per DOF: a vessel's derived K2 = 2 omega M
        loses its small off-diagonal terms); None when the scenario does not build with them
        (e.g. its own gains break a bound)."""
        try:
            params = scenario_from_dict(self.candidate_data(None, self.seeds[0])).params
        except ValueError:
            return None
        out = {}
        for gain in self.space:
            key = f"{gain.section}.{gain.key}"
            found = [p[key] for p in params.values() if key in p]
            if not found:
                return None
            vector = list(found[0]) if gain.per_dof else [found[0]]
            if len(vector) == 9:  # a 3 x 3 matrix, row by row
                vector = vector[::4]
            for name, value in zip(gain.names(), vector, strict=True):
                low, high = self.bounds[name]
                out[name] = min(max(float(value), low), high)
        return out

    def candidate_data(
        self, values: Mapping[str, float] | None, seed: int, sea: str | None = None
    ) -> dict[str, Any]:
        """The scenario data of a candidate (parameter name -> value; None: the scenario's own
        gains) on one seed of one sea (default the first)."""
        sections: dict[str, dict[str, Any]] = {}
        for gain in self.space:
            if values is not None:
                vector = [float(values[name]) for name in gain.names()]
                value = vector if gain.per_dof else vector[0]
                sections.setdefault(gain.section, {})[gain.key] = value
        law = SPACES[self.law].choose
        base = dict(self.seas[sea] if sea is not None else self.data)
        return merged(merged(base, {**law, **sections}), {"environment": {"seed": seed}})

    def infeasible(self, values: Mapping[str, float]) -> str | None:
        """Why a candidate breaks a stability condition on any sea (the contracts' own words;
        with several seas, the sea named), or None."""
        for sea in self.seas:
            where = f"{sea}: " if len(self.seas) > 1 else ""
            try:
                scn = scenario_from_dict(self.candidate_data(values, self.seeds[0], sea))
                for node in ("controller", "observer"):
                    getattr(scn, node)
            except ValueError as exc:
                return where + str(exc)
            problem = damping_problem(scn.controller, float(scn.plant.rate_hz), self.min_damping)
            if problem is not None:
                return where + problem
        return None

    def cells(self, values: Mapping[str, float] | None, seeds: Sequence[int]) -> Cells:
        """A candidate's runs: every sea on every seed (name, node parameters)."""
        out = []
        for sea in self.seas:
            for seed in seeds:
                scn = scenario_from_dict(self.candidate_data(values, seed, sea))
                out.append((scn.name, scn.params))
        return out

    def objectives_of(self, metrics: Sequence[Mapping[str, Any]]) -> list[float]:
        """The means over the seeds' metrics, one per objective (inf if any run failed)."""
        out = []
        for name in self.objectives:
            key = OBJECTIVES[name][0]
            values = [float(m[key]) for m in metrics]
            mean = sum(values) / len(values) if values else math.inf
            out.append(mean if math.isfinite(mean) else math.inf)
        return out


def damping_problem(controller: Any, rate_hz: float, minimum: float) -> str | None:
    """Why the linearised sampled closed loop (dp_control/sampling.py: the controller on its
    model, at every heading it checks) has a pole damped less than `minimum`, or None. A pole z
    of the sampled loop is s = ln(z) / T of a continuous one, its damping ratio -Re(s) / |s|."""
    import cmath

    import numpy as np

    from dp_common.sampled import HEADINGS
    from dp_control.sampling import loop_matrix

    dt = 1.0 / rate_hz
    for psi in HEADINGS:
        for z in np.linalg.eigvals(loop_matrix(controller.config, dt, psi)):
            if abs(z) < 1e-12:
                continue  # a dead-beat pole: no oscillation at all
            s = cmath.log(complex(z)) / dt
            zeta = -s.real / abs(s) if abs(s) > 0 else 1.0
            if zeta < minimum:
                return (
                    f"the sampled closed loop at {rate_hz:g} Hz has a pole damped {zeta:.3f} "
                    f"< {minimum:g} (heading {math.degrees(psi):g} deg; the damping bound)"
                )
    return None


@dataclass
class Counts:
    simulated: int = 0
    infeasible: int = 0
    repeated: int = 0  # asked again: told the stored values, not simulated again
    reasons: dict[str, int] = field(default_factory=dict)

    def refused(self, reason: str) -> None:
        self.infeasible += 1
        short = condition_of(reason)
        self.reasons[short] = self.reasons.get(short, 0) + 1


MARKERS = (  # a refusal's words -> the condition it names
    ("is unstable", "the sampled loop's stability"),
    ("damping bound", "the damping bound"),
    ("d / (3 m)", "PID's omega >= d / (3 m)"),
    ("can carry", "the sample rate (a loop faster than it carries)"),
    ("too high for the cut-off", "the estimator's bandwidth < (w_c + d/m) / 2"),
)


def condition_of(reason: str) -> str:
    """The condition a refusal names (e.g. "the closed-loop condition K1 > I/2 of eq 18-19")."""
    found = re.search(r"violates (the [^:]*?)(?::|$)", reason)
    if found:
        return found.group(1)
    for marker, name in MARKERS:
        if marker in reason:
            return name
    return reason[:80]


def study_name(tuning: Tuning, seed: int, sampler: str, batch: int, start: bool = True) -> str:
    """Names the study by everything its trials depend on (a resume must be the same study)."""
    text = json.dumps(
        {
            "seas": tuning.seas,
            "law": tuning.law,
            "objectives": tuning.objectives,
            "seeds": tuning.seeds,
            "gains": [g.__dict__ for g in tuning.space],
            "bounds": tuning.bounds,
            "seed": seed,
            "sampler": sampler,
            "batch": batch,
            "start": tuning.own() if start else None,
        },
        sort_keys=True,
        default=str,
    )
    return f"{tuning.law}-{hashlib.sha256(text.encode()).hexdigest()[:12]}"


def make_sampler(kind: str, seed: int, batch_number: int, population: int) -> Any:
    import optuna

    batch_seed = int.from_bytes(hashlib.sha256(f"{seed}:{batch_number}".encode()).digest()[:4])
    if kind == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=population, seed=batch_seed)
    if kind == "tpe":
        return optuna.samplers.TPESampler(seed=batch_seed, multivariate=True)
    raise ValueError(f"sampler must be one of {SAMPLERS}, got {kind!r}")


def in_process(jobs: list[Cells]) -> list[list[dict[str, Any]]]:
    """Every job (a candidate's seeds) as one batch of the ensemble core, here."""
    from dp_hil.campaign.cell import run_batch

    return [run_batch(job) for job in jobs]


def on_dask(client: Any) -> Evaluate:
    """Every job as one batch of the ensemble core on a worker of the client's cluster."""
    from dp_hil.campaign.cell import run_batch

    def evaluate(jobs: list[Cells]) -> list[list[dict[str, Any]]]:
        futures = client.map(run_batch, jobs, pure=False)
        return list(client.gather(futures))

    return evaluate


def tune(
    tuning: Tuning,
    trials: int,
    out: Path,
    evaluate: Evaluate,
    seed: int = 1,
    sampler: str = "nsga2",
    batch: int = 8,
    on_batch: Callable[[Any, Counts], None] | None = None,
    start: bool = True,
) -> tuple[Any, Counts]:
    """Run the study to `trials` trials (resuming <out>/study.db); evaluate(jobs) runs each
    job (a candidate's cells: name, params per seed) and gives their results in order. With
    `start`, a new study's trial 0 is the scenario's own gains (Tuning.own): the search starts
    where the engineer stands, and its front is never worse than the hand-tuned design on the
    search seeds."""
    import optuna

    if trials < 1:
        raise ValueError(f"a budget of at least 1 trial, got {trials}")
    if batch < 1:
        raise ValueError(f"batch must be >= 1, got {batch}")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    storage = f"sqlite:///{out / 'study.db'}"
    name = study_name(tuning, seed, sampler, batch, start)
    directions = [optuna.study.StudyDirection.MINIMIZE] * len(tuning.objectives)
    counts = Counts()
    study = optuna.create_study(
        storage=storage, study_name=name, directions=directions, load_if_exists=True
    )
    own = tuning.own() if start else None
    if own is not None and not study.trials:  # a new study (a resumed one has it already)
        study.enqueue_trial(own)
    done = [t for t in study.trials if t.state.is_finished()]
    for t in done:
        if t.user_attrs.get("infeasible"):
            counts.refused(str(t.user_attrs["infeasible"]))
    complete = [t for t in done if t.state == optuna.trial.TrialState.COMPLETE]
    counts.repeated = sum(1 for t in complete if t.user_attrs.get("repeats"))
    counts.simulated = len(complete) - counts.repeated
    cut = _cut_batch(study, tuning)
    if cut:  # a batch interrupted while it ran: run it again, as it would have gone on
        _run_batch(study, tuning, cut, evaluate, counts)
        if on_batch is not None:
            on_batch(study, counts)
    while len([t for t in study.trials if t.state.is_finished()]) < trials:
        finished = len([t for t in study.trials if t.state.is_finished()])
        size = min(batch, trials - finished)
        study.sampler = make_sampler(sampler, seed, finished // batch, max(2, batch))
        _run_batch(study, tuning, _ask(study, tuning, size), evaluate, counts)
        if on_batch is not None:
            on_batch(study, counts)
    return study, counts


Asked = list[tuple[Any, dict[str, float]]]  # (an Optuna trial, its candidate)


def _ask(study: Any, tuning: Tuning, size: int) -> Asked:
    asked = []
    for _ in range(size):
        trial = study.ask()
        values = {
            name: trial.suggest_float(name, low, high, log=True)
            for name, (low, high) in tuning.bounds.items()
        }
        asked.append((trial, values))
    return asked


def _cut_batch(study: Any, tuning: Tuning) -> Asked:
    """The trials asked but never told (the study was stopped while their batch ran): each
    with its whole candidate is run again, so the study goes on exactly as an uninterrupted
    one; one cut while it was being asked (its candidate incomplete) is failed (a waiting one,
    enqueued by hand, is asked as usual)."""
    import optuna

    cut: Asked = []
    for t in study.trials:
        if t.state != optuna.trial.TrialState.RUNNING:
            continue
        if set(t.params) == set(tuning.bounds):
            cut.append((optuna.trial.Trial(study, t._trial_id), dict(t.params)))
        else:
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)
    return cut


def _run_batch(
    study: Any, tuning: Tuning, asked: Asked, evaluate: Evaluate, counts: Counts
) -> None:
    import optuna

    # a candidate the study has simulated already (the sampler can ask for one again, e.g.
    # NSGA-II's crossover of two equal parents) is told its stored values, not run again: the
    # same runs would give the same values; the same one twice in a batch runs once
    known = {
        _key(t.params): list(t.values)
        for t in study.trials
        if t.state == optuna.trial.TrialState.COMPLETE
    }
    jobs: list[Cells] = []
    index: dict[str, int] = {}  # a candidate's key -> its job
    for trial, values in asked:
        reason = tuning.infeasible(values)
        if reason is not None:
            counts.refused(reason)
            trial.set_user_attr("infeasible", reason)
        elif _key(values) not in known and _key(values) not in index:
            index[_key(values)] = len(jobs)
            jobs.append(tuning.cells(values, tuning.seeds))
    results = evaluate(jobs) if jobs else []
    for trial, values in asked:  # told in the order asked: the same trials whatever the timing
        if trial.user_attrs.get("infeasible"):
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
            continue
        key = _key(values)
        if key in known:
            counts.repeated += 1
            trial.set_user_attr("repeats", True)
            study.tell(trial, known[key])
            continue
        got = results[index[key]]
        if not all(r.get("ok") for r in got):
            trial.set_user_attr("error", next(r["error"] for r in got if not r.get("ok")))
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
            continue
        counts.simulated += 1
        known[key] = tuning.objectives_of([r["metrics"] for r in got])
        study.tell(trial, known[key])


def _key(values: Mapping[str, float]) -> str:
    return json.dumps({k: float(v) for k, v in values.items()}, sort_keys=True)


def front(study: Any) -> list[Any]:
    """The Pareto front's trials, by their first objective; a candidate asked again is on it
    once (its first trial)."""
    best = [t for t in study.best_trials if not t.user_attrs.get("repeats")]
    return sorted(best, key=lambda t: t.values[0])


def knee(trials: Sequence[Any], within: float = KNEE_WITHIN) -> Any:
    """The front's trial nearest the utopia point once each objective is scaled to [0, 1] on a
    log scale, over the part of the front whose first objective is within `within` times its
    best (a front of one: that one; a tie: the better first objective). A front's end that lost
    the station (a position RMS 100 times the best for a little less thrust) is on the front,
    and stays in its table and figure, but is no candidate for the knee and does not squash
    the rest together; the log scale counts a factor the same wherever it is. An objective
    that spans less than KNEE_RESOLUTION over that part (every trial saturated alike) is
    scaled by that, not blown up to [0, 1]: a difference in its last digits is no trade-off."""
    if not trials:
        raise ValueError("no feasible candidate was simulated: the front is empty")
    best = min(t.values[0] for t in trials)
    held = sorted(
        (t for t in trials if t.values[0] <= within * best or t.values[0] == best),
        key=lambda t: t.values[0],
    )
    tiny = 1e-300  # an objective of 0 (e.g. no thrust variation at all) stays finite
    logs = [[math.log(max(v, tiny)) for v in t.values] for t in held]
    columns = list(zip(*logs, strict=True))
    lows = [min(c) for c in columns]
    spans = [max(max(c) - min(c), KNEE_RESOLUTION) for c in columns]

    def distance(i: int) -> float:
        return math.hypot(*((v - lo) / s for v, lo, s in zip(logs[i], lows, spans, strict=True)))

    return held[min(range(len(held)), key=distance)]


def held_out(
    tuning: Tuning, candidates: Mapping[str, Mapping[str, float] | None], evaluate: Evaluate
) -> dict[str, dict[str, dict[str, float]]]:
    """Each candidate (None: the scenario's own gains, as hand-tuned) on the held-out seeds the
    search never saw: label -> objective -> the mean and its 95 % interval (campaign summary's
    stats), in the objective's report unit; with several seas also per sea ("label @ sea");
    a failed run is an error naming it."""
    from dp_hil.campaign.summary import stats

    labels = list(candidates)
    jobs = [tuning.cells(candidates[label], tuning.held_out) for label in labels]
    n = len(tuning.held_out)
    out: dict[str, dict[str, dict[str, float]]] = {}
    for label, results in zip(labels, evaluate(jobs), strict=True):
        bad = [r["error"] for r in results if not r.get("ok")]
        if bad:
            raise ValueError(f"{label} on the held-out seeds: {bad[0]}")
        groups = {label: results}
        if len(tuning.seas) > 1:  # the cells are sea by sea, each on every held-out seed
            for i, sea in enumerate(tuning.seas):
                groups[f"{label} @ {sea}"] = results[i * n : (i + 1) * n]
        for key_label, runs in groups.items():
            out[key_label] = {}
            for name in tuning.objectives:
                key, _, scale = OBJECTIVES[name]
                out[key_label][name] = stats([scale * float(r["metrics"][key]) for r in runs])
    return out


def tuned_data(tuning: Tuning, values: Mapping[str, float], name: str) -> dict[str, dict[str, Any]]:
    """Each sea's scenario with the law and these gains: what `dp-hil run` takes (its own seed);
    sea label -> data."""
    out = {}
    for sea, data in tuning.seas.items():
        tuned = tuning.candidate_data(values, _seed_of(data), sea)
        out[sea] = {**tuned, "name": name if len(tuning.seas) == 1 else f"{name}-{sea}"}
    return out


def _seed_of(data: Mapping[str, Any]) -> int:
    environment = data.get("environment")
    if isinstance(environment, Mapping) and "seed" in environment:
        return int(environment["seed"])
    return 0
