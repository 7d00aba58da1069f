"""report.md for a recorded run: scenario parameters, metrics, the figures."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dp_hil.analysis.figures import DEFAULT_STYLE, FIGURES, FigureStyle, all_figures, disturbance
from dp_hil.analysis.runs import RecordedRun, estimate_metrics, load_run, reestimate
from dp_hil.provenance import describe


def readable(value: Any) -> Any:
    """value with every float to 6 significant digits (22.040000000000003 -> 22.04)."""
    if isinstance(value, float):
        return float(f"{value:.6g}")
    if isinstance(value, dict):
        return {k: readable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [readable(v) for v in value]
    return value


def _table(rows: Sequence[tuple[str, Any]]) -> list[str]:
    out = ["| key | value |", "|---|---|"]
    out += [
        f"| `{k}` | {json.dumps(readable(v)) if not isinstance(v, str) else v} |" for k, v in rows
    ]
    return out


def figure_lines(figures: Sequence[Path], out_dir: Path) -> list[str]:
    lines = []
    for fig in figures:
        title = FIGURES.get(fig.name, fig.stem)
        lines += [f"### {title}", f"![{fig.stem}]({fig.relative_to(out_dir)})", ""]
    return lines


def write_report(
    run: RecordedRun,
    metrics: dict[str, Any],
    figures: Sequence[Path],
    out_dir: Path,
    extra: Sequence[str] = (),
) -> Path:
    lines = [
        f"# dp_hil run report: {run.name} ({run.mode})",
        "",
        f"Bag: `{run.bag}` ({'complete' if run.complete else 'TRUNCATED: repair it'}), "
        f"namespace `{run.namespace}`, {len(run.trajectory.t)} state samples, "
        f"{run.trajectory.t[-1]:.2f} s."
        + (
            " Invalid records skipped: "
            + ", ".join(f"{n} on {t}" for t, n in sorted(run.skipped.items()))
            + "."
            if run.skipped
            else ""
        ),
        "",
        "## Metrics",
        *_table([(k, v) for k, v in metrics.items() if k != "graph"]),
        "",
        "## Figures",
    ]
    lines += figure_lines(figures, out_dir)
    lines += list(extra)
    lines += ["## Parameters of the run", ""]
    for node, values in run.params.items():
        lines += [f"### {node}", *_table(sorted(values.items())), ""]
    if not run.params:
        lines.append("(the bag carries no dp_hil run info: defaults were assumed)")
    lines += ["", "## Messages per topic", *_table(sorted(run.counts.items()))]
    lines += ["", "## Provenance", "", *(f"- {line}" for line in describe(run.provenance))]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def analyze_bag(
    bag: Path,
    out_dir: Path,
    observer_gains: Sequence[float] = (),
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[RecordedRun, dict[str, Any], Path]:
    """Metrics, figures and report.md of one bag; each observer gain g adds the estimate that
    K0 = g I would have given on the recorded twist and applied thrust (offline re-run).
    style: the figures' formats and dpi."""
    run = load_run(bag)
    metrics = run.metrics()
    fig_dir = out_dir / "figures"
    series = [(run.name, run.trajectory, run.eta_d)]
    figures = all_figures(series, fig_dir, run.environment, style, run.thrusters)
    extra: list[str] = []
    if observer_gains:
        tr = run.trajectory
        reruns = []
        metrics["observer_reestimate"] = {}
        for g in observer_gains:
            d_hat = reestimate(run, np.diag([g, g, g]))
            reruns.append((f"$K_0 = {g:g}\\,I$ (offline)", tr.t, d_hat))
            metrics["observer_reestimate"][f"{g:g}"] = estimate_metrics(tr.t, d_hat, tr.d_true)
        metrics["observer_recorded"] = estimate_metrics(tr.t, tr.d_hat, tr.d_true)
        path = disturbance(series, fig_dir / "observer_reestimate.png", reruns, style)
        figures.append(path)
        extra += [
            "## Observer re-run on the recorded data",
            "",
            *_table(sorted(metrics["observer_reestimate"].items())),
            "",
        ]
    (out_dir / "analysis.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return run, metrics, write_report(run, metrics, figures, out_dir, extra)


def compare_bags(
    bag_a: Path, bag_b: Path, out_dir: Path, style: FigureStyle = DEFAULT_STYLE
) -> tuple[dict[str, Any], Path]:
    """Overlay two runs: the figures with both (A in one colour, B in another, on every
    panel), and their metrics side by side."""
    runs = [load_run(bag_a), load_run(bag_b)]
    labels = [f"A: {runs[0].name}", f"B: {runs[1].name}"]
    figures = all_figures(
        [(lab, r.trajectory, r.eta_d) for lab, r in zip(labels, runs, strict=True)],
        out_dir / "figures",
        style=style,
        thrusters=runs[0].thrusters,
    )
    metrics = {"A": runs[0].metrics(), "B": runs[1].metrics()}
    lines = [
        "# dp_hil comparison",
        "",
        f"A: `{bag_a}`",
        f"B: `{bag_b}`",
        "",
        "| metric | A | B |",
        "|---|---|---|",
    ]
    for key in metrics["A"]:
        lines.append(
            f"| `{key}` | {json.dumps(metrics['A'][key])} | {json.dumps(metrics['B'].get(key))} |"
        )
    lines.append("")
    lines += figure_lines(figures, out_dir)
    path = out_dir / "compare.md"
    path.write_text("\n".join(lines) + "\n")
    return metrics, path
