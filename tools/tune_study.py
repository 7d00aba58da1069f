"""Issue 27's acceptance study: `dp-hil tune` of backstepping + observer and of PID, each with
the same budget on the same seeds, in sea_moderate and sea_rough, with the small thrusters
(1 / 1 / 1.5 N) and with the scenarios' own 4 / 4 / 2 N; then one figure of both laws' fronts
per condition and the table of the knees and the hand-tuned gains on the held-out seeds.

    python tools/tune_study.py [--trials 40] [--seeds 4] [--held-out 8] [--duration 60]
                               [--batch 8] [--out runs/tune_study] [-- extra dp-hil tune args]
    python tools/tune_study.py --table runs/tune_study [--figure docs/figures/tune_fronts.png]

Each study is `dp-hil tune` in a process of its own, to <out>/<sea>-<thrusters>-<law>; one
already done is resumed (its study.db), so the command can be run again after an interruption.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

SEAS = ("sea_moderate", "sea_rough")
THRUSTERS = {"small": "1,1,1.5", "4-4-2": "4,4,2"}
LAWS = ("backstepping", "pid")
LABELS = {"backstepping": "backstepping + observer", "pid": "PID"}


def study_dir(out: Path, sea: str, thrusters: str, law: str) -> Path:
    return out / f"{sea}-{thrusters}-{law}"


def run_all(args: argparse.Namespace, extra: list[str]) -> None:
    for sea in SEAS:
        for thrusters, limits in THRUSTERS.items():
            for law in LAWS:
                where = study_dir(args.out, sea, thrusters, law)
                argv = [str(Path(sys.executable).with_name("dp-hil")), "tune",
                        f"config/scenarios/{sea}.yaml", "--law", law,
                        "--thrust-limits", limits, "--trials", str(args.trials),
                        "--seeds", str(args.seeds), "--held-out", str(args.held_out),
                        "--duration", str(args.duration), "--batch", str(args.batch),
                        "--out", str(where), *extra]  # fmt: skip
                started = time.monotonic()
                print(f"[tune_study] {where.name}: {' '.join(argv[2:])}", flush=True)
                subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
                print(f"[tune_study] {where.name}: {time.monotonic() - started:.0f} s", flush=True)


def cell(s: dict[str, float]) -> str:
    return f"{s['mean']:.4g} [{s['ci95_low']:.4g}, {s['ci95_high']:.4g}]"


def table(out: Path) -> str:
    lines = [
        "| sea | thrusters | law | trials simulated / asked again / refused | gains | "
        "position RMS [mm] | thrust variation [N] |",
        "|---|---|---|---|---|---|---|",
    ]
    for sea in SEAS:
        for thrusters in THRUSTERS:
            for law in LAWS:
                path = study_dir(out, sea, thrusters, law) / "front.json"
                if not path.exists():
                    continue
                data = json.loads(path.read_text())
                counts = f"{data['simulated']} / {data.get('repeated', 0)} / {data['infeasible']}"
                for label in ("knee", "scenario's own"):
                    held = data["held_out"][label]
                    lines.append(
                        f"| {sea} | {thrusters} | {LABELS[law]} | {counts} | {label} | "
                        f"{cell(held['position_rms'])} | {cell(held['thrust_variation'])} |"
                    )
    return "\n".join(lines)


def fronts(out: Path, sea: str, thrusters: str) -> dict[str, list[tuple[float, float]]]:
    """Each law's front on the search seeds: (position RMS [mm], thrust variation [N])."""
    got = {}
    for law in LAWS:
        path = study_dir(out, sea, thrusters, law) / "front.json"
        if path.exists():
            data = json.loads(path.read_text())
            trials = {t["number"]: t for t in data["trials"]}
            got[law] = sorted((1e3 * trials[n]["values"][0], trials[n]["values"][1])
                              for n in data["front"])  # fmt: skip
    return got


def best_within(front: list[tuple[float, float]], thrust: float) -> float | None:
    """The lowest position RMS of a front at a thrust variation no greater than `thrust`."""
    within = [rms for rms, variation in front if variation <= thrust]
    return min(within) if within else None


def who_wins(out: Path) -> str:
    """Per condition, the fronts against each other on the search seeds: how many of a law's
    front points the other's front dominates, and at each law's knee's thrust variation the
    other's best position RMS (the same effort, the other law)."""
    lines = ["| sea | thrusters | front points dominated by the other law's front | "
             "at the other's knee's thrust variation: position RMS [mm] |",
             "|---|---|---|---|"]  # fmt: skip
    for sea in SEAS:
        for thrusters in THRUSTERS:
            got = fronts(out, sea, thrusters)
            if len(got) < 2:
                continue
            a, b = (got[law] for law in LAWS)
            dominated = [sum(any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in other)
                             for p in mine) for mine, other in ((a, b), (b, a))]  # fmt: skip
            knees = {}
            for law in LAWS:
                data = json.loads((study_dir(out, sea, thrusters, law) / "front.json").read_text())
                knees[law] = (1e3 * data["knee"]["values"][0], data["knee"]["values"][1])
            same_effort = []
            for law, other in (LAWS, LAWS[::-1]):
                rms = best_within(got[law], knees[other][1])
                shown = f"{rms:.4g}" if rms is not None else "none that low"
                same_effort.append(f"{LABELS[law]} {shown} at {knees[other][1]:.3g} N "
                                   f"({LABELS[other]}'s knee {knees[other][0]:.4g})")  # fmt: skip
            lines.append(
                f"| {sea} | {thrusters} | {LABELS[LAWS[0]]} {dominated[0]} of {len(a)}, "
                f"{LABELS[LAWS[1]]} {dominated[1]} of {len(b)} | {'; '.join(same_effort)} |"
            )
    return "\n".join(lines)


def figure(out: Path, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 8.5), dpi=110)
    axes = fig.subplots(len(SEAS), len(THRUSTERS))
    for i, sea in enumerate(SEAS):
        for j, thrusters in enumerate(THRUSTERS):
            ax = axes[i][j]
            for k, law in enumerate(LAWS):
                front_json = study_dir(out, sea, thrusters, law) / "front.json"
                if front_json.exists():
                    _draw(ax, json.loads(front_json.read_text()), f"C{k}", LABELS[law])
            ax.set_title(f"{sea}, thrusters {THRUSTERS[thrusters].replace(',', ' / ')} N")
            ax.set_xlabel("position RMS [mm] (search seeds)")
            ax.set_ylabel("thrust variation [N]")
            ax.set_xscale("log")
            ax.grid(alpha=0.3, which="both")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
    fig.suptitle("dp-hil tune: each law's trials and front on the search seeds, its knee (star); "
                 "on the held-out seeds the knee (diamond) and the hand-tuned gains (cross)",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def _draw(ax: Any, data: dict[str, Any], color: str, label: str) -> None:
    trials = {t["number"]: t for t in data["trials"] if t["values"] is not None}
    done = list(trials.values())
    ax.scatter([1e3 * t["values"][0] for t in done], [t["values"][1] for t in done], s=8,
               color=color, alpha=0.25)  # fmt: skip
    front = sorted((trials[n] for n in data["front"]), key=lambda t: t["values"][0])
    ax.plot([1e3 * t["values"][0] for t in front], [t["values"][1] for t in front], "o-",
            color=color, ms=4, label=f"{label}: front")  # fmt: skip
    knee = data["knee"]["values"]
    ax.plot([1e3 * knee[0]], [knee[1]], "*", ms=14, color=color, markeredgecolor="k")
    held = data["held_out"]["knee"]
    ax.plot([held["position_rms"]["mean"]], [held["thrust_variation"]["mean"]], "D", ms=7,
            color=color, markeredgecolor="k", label=f"{label}: knee, held out")  # fmt: skip
    own = data["held_out"]["scenario's own"]
    ax.plot([own["position_rms"]["mean"]], [own["thrust_variation"]["mean"]], "x", ms=10,
            mew=2, color=color, label=f"{label}: hand-tuned, held out")  # fmt: skip


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--held-out", type=int, default=8)
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--out", type=Path, default=Path("runs/tune_study"))
    p.add_argument("--table", type=Path, default=None, help="the table of studies made before")
    p.add_argument("--figure", type=Path, default=None, help="(default <out>/fronts.png)")
    args, extra = p.parse_known_args()
    extra = [a for a in extra if a != "--"]
    out = args.table or args.out
    if args.table is None:
        run_all(args, extra)
    figure(out, args.figure or out / "fronts.png")
    print(table(out))
    print()
    print(who_wins(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
