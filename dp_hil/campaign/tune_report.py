"""What `dp-hil tune` writes: the front (figure and JSON of every trial), the knee as a scenario
`dp-hil run` takes, and the held-out comparison against the scenario's own gains."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from dp_hil.campaign.tune import OBJECTIVES, Counts, Tuning


def _label(name: str) -> str:
    return f"{name.replace('_', ' ')} [{OBJECTIVES[name][1]}]"


def _shown(name: str, value: float) -> float:
    return OBJECTIVES[name][2] * value


def knee_file(sea: str, seas: int) -> str:
    """The knee's scenario file of a sea: knee.yaml, or knee-<sea>.yaml of several."""
    return "knee.yaml" if seas == 1 else f"knee-{sea.replace('/', '-')}.yaml"


def figure(study: Any, pareto: Sequence[Any], knee: Any, tuning: Tuning, path: Path) -> Path:
    """The first two objectives of every simulated trial, the front and the knee marked."""
    from matplotlib.figure import Figure  # no pyplot, no backend chosen

    a, b = tuning.objectives[:2]
    done = [t for t in study.trials if t.values is not None]
    fig = Figure(figsize=(6.4, 4.8), dpi=120)
    ax = fig.subplots()
    ax.scatter([_shown(a, t.values[0]) for t in done], [_shown(b, t.values[1]) for t in done],
               s=12, color="0.7", label="trials")  # fmt: skip
    ax.plot([_shown(a, t.values[0]) for t in pareto], [_shown(b, t.values[1]) for t in pareto],
            "o-", color="C0", label="front")  # fmt: skip
    ax.plot([_shown(a, knee.values[0])], [_shown(b, knee.values[1])], "*", ms=14, color="C3",
            label="knee")  # fmt: skip
    ax.set_xlabel(_label(a))
    ax.set_ylabel(_label(b))
    ax.set_title(f"{tuning.law}: {len(done)} trials simulated, front of {len(pareto)}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    return path


def write(
    out: Path,
    study: Any,
    pareto: Sequence[Any],
    knee: Any,
    tuning: Tuning,
    counts: Counts,
    held: Mapping[str, Mapping[str, Mapping[str, float]]],
    knee_data: Mapping[str, Mapping[str, Any]],
    header: Sequence[str],
) -> str:
    """front.json, the knee's scenario per sea (knee.yaml, or knee-<sea>.yaml of several),
    front.png and tune.md in out; the markdown's text."""
    trials = [
        {"number": t.number, "state": t.state.name, "params": t.params, "values": t.values,
         **({"infeasible": t.user_attrs["infeasible"]} if "infeasible" in t.user_attrs else {})}
        for t in study.trials
    ]  # fmt: skip
    payload = {
        "tuning": {  # what the study searched: enough to make any trial again (dp-hil rerun)
            "seas": tuning.seas,
            "law": tuning.law,
            "objectives": list(tuning.objectives),
            "seeds": list(tuning.seeds),
            "held_out": list(tuning.held_out),
            "gains": list(tuning.gains),
            "ranges": {k: list(v) for k, v in tuning.ranges.items()},
            "min_damping": tuning.min_damping,
        },
        "law": tuning.law,
        "objectives": list(tuning.objectives),
        "seeds": list(tuning.seeds),
        "held_out_seeds": list(tuning.held_out),
        "seas": list(tuning.seas),
        "simulated": counts.simulated,
        "repeated": counts.repeated,
        "infeasible": counts.infeasible,
        "refused_by": counts.reasons,
        "front": [t.number for t in pareto],
        "knee": {"number": knee.number, "params": knee.params, "values": knee.values},
        "held_out": held,
        "trials": trials,
    }
    (out / "front.json").write_text(json.dumps(payload, indent=1) + "\n")
    for sea, data in knee_data.items():
        path = out / knee_file(sea, len(knee_data))
        path.write_text(yaml.safe_dump(dict(data), sort_keys=False))
    figure(study, pareto, knee, tuning, out / "front.png")
    text = markdown(tuning, counts, pareto, knee, held, header)
    (out / "tune.md").write_text(text)
    return text


def markdown(
    tuning: Tuning,
    counts: Counts,
    pareto: Sequence[Any],
    knee: Any,
    held: Mapping[str, Mapping[str, Mapping[str, float]]],
    header: Sequence[str],
) -> str:
    names = tuning.objectives
    lines = [*header, ""]
    why = "; ".join(f"{n} x {r}" for r, n in counts.reasons.items())
    again = f", {counts.repeated} asked again (their stored values, not run again)"
    lines.append(
        f"Trials: {counts.simulated} simulated{again if counts.repeated else ''}, "
        f"{counts.infeasible} refused before simulation by a stability condition"
        + (f": {why}" if why else "")
    )
    lines += ["", "Front (search seeds " + ", ".join(map(str, tuning.seeds)) + "):", ""]
    gains = list(pareto[0].params) if pareto else []
    lines.append("| trial | " + " | ".join(_label(n) for n in names) + " | " + " | ".join(gains)
                 + " |")  # fmt: skip
    lines.append("|" + "---|" * (1 + len(names) + len(gains)))
    for t in pareto:
        star = " (knee)" if t.number == knee.number else ""
        cells = [f"{_shown(n, v):.4g}" for n, v in zip(names, t.values, strict=True)]
        cells += [f"{t.params[g]:.4g}" for g in gains]
        lines.append(f"| {t.number}{star} | " + " | ".join(cells) + " |")
    lines += ["", "Held out (seeds " + ", ".join(map(str, tuning.held_out)) + ", never searched):",
              ""]  # fmt: skip
    lines.append("| gains | " + " | ".join(f"{_label(n)}: mean [95 % interval]" for n in names)
                 + " |")  # fmt: skip
    lines.append("|" + "---|" * (1 + len(names)))
    for label, by_objective in held.items():
        cells = [
            f"{s['mean']:.4g} [{s['ci95_low']:.4g}, {s['ci95_high']:.4g}]"
            for s in (by_objective[n] for n in names)
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
