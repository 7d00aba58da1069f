"""A campaign's results pooled per group (every axis but the seed): mean, std and the 95 %
interval of the mean (Student t) per metric; CSV, markdown and box plots."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dp_hil.campaign.spec import Campaign

METRICS = (
    ("position_rms_m", "pos RMS [mm]", 1e3),
    ("max_position_error_m", "max excursion [mm]", 1e3),
    ("heading_rms_deg", "heading RMS [deg]", 1.0),
    ("thrust_energy", "thrust energy", 1.0),
    ("saturated_fraction", "saturated [%]", 100.0),
    ("thrust_variation_rms_N", "thrust variation [N]", 1.0),
)
# two-sided 95 % Student t quantiles by degrees of freedom (1..30); beyond: the normal's 1.96
_T95 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)  # fmt: skip


def t95(n: int) -> float:
    """Half-width factor of the 95 % interval of a mean of n samples."""
    return _T95[n - 2] if 2 <= n <= 31 else 1.96


def stats(values: Sequence[float]) -> dict[str, float]:
    v = np.asarray(values, dtype=float)
    n = v.size
    mean = float(v.mean()) if n else math.nan
    std = float(v.std(ddof=1)) if n > 1 else 0.0
    half = t95(n) * std / math.sqrt(n) if n > 1 else math.nan
    return {"n": n, "mean": mean, "std": std, "ci95_low": mean - half, "ci95_high": mean + half}


def groups(campaign: Campaign, stored: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """group -> {labels, metric -> stats, failed: [cell labels]}."""
    out: dict[str, dict[str, Any]] = {}
    for cell in campaign.cells:
        g = out.setdefault(
            cell.group,
            {
                "labels": {a: v for a, v in cell.labels.items() if a != "seed"},
                "values": {k: [] for k, _, _ in METRICS},
                "failed": [],
            },
        )
        record = stored.get(cell.key)
        if record is None or not record.get("ok"):
            g["failed"].append(cell.label)
            continue
        for k, _, _ in METRICS:
            g["values"][k].append(float(record["metrics"][k]))
    for g in out.values():
        g["stats"] = {k: stats(v) for k, v in g["values"].items()}
    return out


def write_csv(summary: dict[str, dict[str, Any]], path: Path) -> Path:
    axes = sorted({a for g in summary.values() for a in g["labels"]})
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([*axes, "metric", "n", "mean", "std", "ci95_low", "ci95_high", "failed"])
        for g in summary.values():
            for k, _, _ in METRICS:
                s = g["stats"][k]
                w.writerow(
                    [
                        *(g["labels"].get(a, "") for a in axes),
                        k,
                        s["n"],
                        *(f"{s[c]:.6g}" for c in ("mean", "std", "ci95_low", "ci95_high")),
                        len(g["failed"]),
                    ]
                )
    return path


def markdown(summary: dict[str, dict[str, Any]]) -> str:
    """One row per group: mean +- std [95 % interval] per metric (in the column's unit)."""
    head = "| group | n | " + " | ".join(t for _, t, _ in METRICS) + " |"
    lines = [head, "|---" * (len(METRICS) + 2) + "|"]
    for name, g in summary.items():
        cells = []
        for k, _, f in METRICS:
            s = g["stats"][k]
            if not s["n"]:
                cells.append("-")
                continue
            cells.append(
                f"{s['mean'] * f:.3g} ± {s['std'] * f:.2g} "
                f"[{s['ci95_low'] * f:.3g}, {s['ci95_high'] * f:.3g}]"
            )
        failed = f" ({len(g['failed'])} failed)" if g["failed"] else ""
        n = g["stats"][METRICS[0][0]]["n"]
        lines.append(f"| {name}{failed} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def box_plots(summary: dict[str, dict[str, Any]], out_dir: Path) -> list[Path]:
    """One figure per metric: a box per group (the seeds' spread)."""
    from matplotlib.figure import Figure  # no pyplot, no backend chosen (dp_hil.analysis.figures)

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    names = list(summary)
    for k, title, f in METRICS:
        fig = Figure(figsize=(max(6.0, 0.6 * len(names) + 2.0), 5.0), layout="constrained")
        ax = fig.subplots()
        data = [np.asarray(summary[n]["values"][k], float) * f for n in names]
        ax.boxplot([d if d.size else [np.nan] for d in data], showmeans=True)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=60, ha="right", fontsize=7)
        ax.set_ylabel(title)
        ax.grid(True, axis="y", alpha=0.3)
        path = out_dir / f"box_{k}.png"
        fig.savefig(path, dpi=150)
        paths.append(path)
    return paths
