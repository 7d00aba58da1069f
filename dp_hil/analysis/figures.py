"""The paper's figures (Fig. 2-5) and the disturbance estimate, for one run or several overlaid."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from dp_common.arrays import FloatArray
from dp_hil.sim.trajectory import Trajectory

Series = tuple[str, Trajectory, FloatArray]  # (label, trajectory, eta_d)
FIGURES = {
    "fig2_offsets.png": "Fig. 2 - dynamic positioning offsets",
    "fig3_velocities.png": "Fig. 3 - ship speed",
    "fig4_forces.png": "Fig. 4 - ship force/torque efforts",
    "fig5_trajectory.png": "Fig. 5 - ship dynamic positioning evolution",
    "fig6_disturbance.png": "Disturbance estimate d_hat against the truth d",
    "observer_reestimate.png": "Observer re-run offline with other gains on the recorded data",
}


def _three(title: str, ylabels: Sequence[str]) -> tuple[Figure, Sequence[Axes]]:
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    fig.suptitle(title)
    for ax, label in zip(axes, ylabels, strict=True):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _per_axis(
    series: Sequence[Series],
    path: Path,
    ylabels: Sequence[str],
    values: Callable[[Trajectory, FloatArray], tuple[FloatArray, FloatArray, FloatArray]],
) -> Path:
    fig, axes = _three(FIGURES[path.name], ylabels)
    for label, tr, eta_d in series:
        for ax, y in zip(axes, values(tr, eta_d), strict=True):
            ax.plot(tr.t, y, label=label)
    axes[0].legend()
    return _save(fig, path)


def offsets(series: Sequence[Series], path: Path) -> Path:
    def values(tr: Trajectory, eta_d: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        heading = (tr.eta[:, 2] - eta_d[2] + math.pi) % (2 * math.pi) - math.pi
        return tr.eta[:, 0] - eta_d[0], tr.eta[:, 1] - eta_d[1], np.degrees(heading)

    return _per_axis(series, path, ["x - x_d [m]", "y - y_d [m]", "psi - psi_d [deg]"], values)


def velocities(series: Sequence[Series], path: Path) -> Path:
    return _per_axis(
        series,
        path,
        ["u [m/s]", "v [m/s]", "r [deg/s]"],
        lambda tr, _: (tr.nu[:, 0], tr.nu[:, 1], np.degrees(tr.nu[:, 2])),
    )


def forces(series: Sequence[Series], path: Path) -> Path:
    fig, axes = _three(FIGURES[path.name], ["X [N]", "Y [N]", "N [N m]"])
    for label, tr, _ in series:
        t = tr.t[: len(tr.tau_cmd)]
        for i, ax in enumerate(axes):
            ax.plot(t, tr.tau_cmd[:, i], label=f"{label} demand")
            ax.plot(t, tr.tau_applied[:, i], "--", label=f"{label} applied")
    axes[0].legend(fontsize="small")
    return _save(fig, path)


def trajectory(series: Sequence[Series], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 7))
    fig.suptitle(FIGURES[path.name])
    for label, tr, eta_d in series:
        # NED: north (x) up, east (y) to the right
        (line,) = ax.plot(tr.eta[:, 1], tr.eta[:, 0], label=label)
        step = max(1, len(tr.t) // 20)
        psi = tr.eta[::step, 2]
        ax.quiver(
            tr.eta[::step, 1],
            tr.eta[::step, 0],
            np.sin(psi),
            np.cos(psi),
            color=line.get_color(),
            scale=25,
            width=0.004,
        )
        ax.plot(tr.eta[0, 1], tr.eta[0, 0], "o", color=line.get_color())
        ax.plot(eta_d[1], eta_d[0], "kx", markersize=12)
    ax.set_xlabel("y (east) [m]")
    ax.set_ylabel("x (north) [m]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return _save(fig, path)


def disturbance(
    series: Sequence[Series], path: Path, extra: Sequence[tuple[str, FloatArray, FloatArray]] = ()
) -> Path:
    fig, axes = _three(FIGURES[path.name], ["d_1 [N]", "d_2 [N]", "d_3 [N m]"])
    for label, tr, _ in series:
        n = len(tr.d_true)
        for i, ax in enumerate(axes):
            ax.plot(tr.t, tr.d_hat[:, i], label=f"{label} d_hat")
            ax.plot(tr.t[:n], tr.d_true[:, i], "k--", label=f"{label} d")
    for label, t, d_hat in extra:
        for i, ax in enumerate(axes):
            ax.plot(t, d_hat[:, i], ":", label=label)
    axes[0].legend(fontsize="small")
    return _save(fig, path)


def all_figures(series: Sequence[Series], out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        offsets(series, out_dir / "fig2_offsets.png"),
        velocities(series, out_dir / "fig3_velocities.png"),
        forces(series, out_dir / "fig4_forces.png"),
        trajectory(series, out_dir / "fig5_trajectory.png"),
        disturbance(series, out_dir / "fig6_disturbance.png"),
    ]
