"""Thrust allocation u = B^-1 tau (eq 15's B^-1) with thruster limits (eq 21-22).

Methods:
- 'clip': solve B u = tau, then clip each thruster on its own (eq 22 taken literally). Simple,
  but it changes the direction of the achieved force when any thruster saturates.
- 'scale': solve, then scale the whole vector by one factor so the most loaded thruster sits at
  its limit: the achieved force keeps the demanded direction, only shorter.
- 'qp': constrained least squares over the thruster box, min |W (B u - tau)|^2 subject to
  |u_i| <= u_max_i, with W = diag(weights) setting priorities (e.g. [1, 1, 10]: heading first).
  Solved exactly: the optimum of this convex problem lies on one face of the box (each thruster
  free, at +max or at -max); for every face the free thrusters solve an unconstrained weighted
  least-squares problem, and the best feasible face is the optimum. 3^n faces: 27 for CS2.
  Ties (a rank-deficient face) are broken by the smallest total thrust.
For a non-square B (more thrusters than DOF) the unsaturated solution is the minimum-norm one.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray, Rows, float_rows, rows_times
from dp_common.frames import mv
from dp_common.thrusters import CS2_THRUSTERS, Thruster, saturate, thrust_limits, thrust_matrix
from dp_common.validation import one_of

METHODS = ("clip", "scale", "qp")
# faces of the thruster box the exact 'qp' solver enumerates (3^n); beyond this use a QP library
MAX_QP_THRUSTERS = 8
# B with a condition number above this is rejected: allocation would amplify noise wildly.
MAX_CONDITION = 1e6


@dataclass(frozen=True, eq=False)
class AllocationConfig:
    """Thruster set (geometry and allocation limits) and the saturation method."""

    thrusters: tuple[Thruster, ...] = CS2_THRUSTERS
    method: str = "clip"
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)  # 'qp' priorities on X, Y, N
    B: FloatArray = field(init=False, repr=False)
    B_pinv: FloatArray = field(init=False, repr=False)
    limits: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        one_of("allocation method", self.method, METHODS)
        w = tuple(float(x) for x in self.weights)
        if len(w) != 3 or not all(math.isfinite(x) and x > 0.0 for x in w):
            raise ValueError(
                f"allocation weights must be 3 finite numbers > 0, got {self.weights!r}"
            )
        object.__setattr__(self, "weights", w)
        if self.method == "qp" and len(self.thrusters) > MAX_QP_THRUSTERS:
            raise ValueError(
                f"allocation method 'qp' enumerates 3^n faces; {len(self.thrusters)} thrusters "
                f"> {MAX_QP_THRUSTERS}"
            )
        turning = [t.name for t in self.thrusters if t.rotates]
        if turning:
            raise ValueError(
                f"thrusters {turning} are azimuths: allocation method {self.method!r} works "
                "on fixed thrusters; use pinv or constrained"
            )
        uneven = [t.name for t in self.thrusters if t.astern_N != t.max_thrust_N]
        if uneven:
            raise ValueError(
                f"thrusters {uneven} have other limits astern than ahead: allocation method "
                f"{self.method!r} clips to +/- one limit; use constrained"
            )
        b = thrust_matrix(self.thrusters)
        if b.shape[1] < 3:
            raise ValueError(
                f"thrusters: B is {b.shape[0]}x{b.shape[1]}; at least 3 thrusters are needed "
                "to control surge, sway and yaw"
            )
        sv = np.linalg.svd(b, compute_uv=False)
        cond = float(sv[0] / sv[-1]) if sv[-1] > 0.0 else float("inf")
        if not cond < MAX_CONDITION:
            raise ValueError(
                f"thrusters: B is singular or ill-conditioned (condition number {cond:.3g} >= "
                f"{MAX_CONDITION:g}); check the thruster axes and lever arms, B = {b.tolist()}"
            )
        object.__setattr__(self, "B", b)
        object.__setattr__(self, "B_pinv", np.linalg.pinv(b))
        object.__setattr__(self, "limits", thrust_limits(self.thrusters))

    @property
    def thruster_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)


@dataclass(frozen=True, eq=False)
class Allocation:
    """u: thruster forces to command [N], shape (n,); tau_achieved = B u; saturated flag."""

    u: FloatArray
    u_unconstrained: FloatArray
    tau_achieved: FloatArray
    saturated: Any  # bool; per member (N,) for a batch


def allocate(cfg: AllocationConfig, tau: ArrayLike) -> Allocation:
    """Thruster forces for the generalized force demand tau [N, N, N m], within the limits.

    One demand (3,) or a batch (N, 3); for a batch u is (N, n) and `saturated` per member."""
    t = np.asarray(tau, dtype=float)
    if t.shape == (3,) and cfg.method != "qp":
        return _allocate_one(cfg, t)
    if t.shape[-1:] != (3,) or t.ndim > 2 or not np.all(np.isfinite(t)):
        raise ValueError(f"tau must be 3 finite numbers, got {np.asarray(tau).tolist()}")
    u0 = mv(cfg.B_pinv, t)
    peak = np.max(np.abs(u0) / cfg.limits, axis=-1, keepdims=True)
    if cfg.method == "clip":  # within the limits clipping changes nothing
        u = saturate(u0, cfg.limits)
    elif cfg.method == "scale":
        u = u0 / np.maximum(peak, 1.0)
    else:
        u = u0.copy()
        weights = np.asarray(cfg.weights)
        rows = np.atleast_2d(u)
        for i in np.flatnonzero(np.atleast_2d(peak)[:, 0] > 1.0):
            limits = np.atleast_2d(cfg.limits)[i % len(np.atleast_2d(cfg.limits))]
            rows[i] = box_least_squares(cfg.B, np.atleast_2d(t)[i], limits, weights)
    saturated = peak[..., 0] > 1.0
    return Allocation(u, u0, mv(cfg.B, u), bool(saturated) if t.ndim == 1 else saturated)


@functools.lru_cache(maxsize=64)
def _rows(cfg: AllocationConfig) -> tuple[Rows, Rows, tuple[float, ...]]:
    """B^-1 and B of one thruster set as rows of floats, and its limits."""
    return float_rows(cfg.B_pinv), float_rows(cfg.B), tuple(cfg.limits.tolist())


def _allocate_one(cfg: AllocationConfig, t: FloatArray) -> Allocation:
    """allocate() of one demand by 'clip' or 'scale' in float arithmetic: the same operations
    without a numpy call per 3-vector (the in-process loop's allocation was mostly those)."""
    pinv, b, limits = _rows(cfg)
    t0, t1, t2 = t.tolist()
    if not (math.isfinite(t0) and math.isfinite(t1) and math.isfinite(t2)):
        raise ValueError(f"tau must be 3 finite numbers, got {[t0, t1, t2]}")
    u0 = rows_times(pinv, t0, t1, t2)
    peak = max(abs(x) / limit for x, limit in zip(u0, limits, strict=True))
    if cfg.method == "clip":
        u = [min(max(x, -limit), limit) for x, limit in zip(u0, limits, strict=True)]
    else:
        u = [x / max(peak, 1.0) for x in u0]
    tau = [sum(bi * ui for bi, ui in zip(row, u, strict=True)) for row in b]
    return Allocation(np.array(u), np.array(u0), np.array(tau), peak > 1.0)


def box_least_squares(
    B: FloatArray, tau: FloatArray, limits: FloatArray, weights: FloatArray
) -> FloatArray:
    """argmin |W (B u - tau)|^2 s.t. |u| <= limits, exact by enumerating the box's faces."""
    n = B.shape[1]
    wb, wt = weights[:, None] * B, weights * tau
    best: tuple[float, float, FloatArray] | None = None
    for face in itertools.product((-1, 0, 1), repeat=n):
        fixed = np.array(face, dtype=float)
        if np.any(np.isinf(limits[fixed != 0])):
            continue  # an unlimited thruster is never at a bound
        u = np.where(fixed != 0, fixed * np.where(np.isinf(limits), 0.0, limits), 0.0)
        free = fixed == 0
        if free.any():
            rhs = wt - wb[:, ~free] @ u[~free]
            u[free] = np.linalg.lstsq(wb[:, free], rhs, rcond=None)[0]
            if np.any(np.abs(u[free]) > limits[free] * (1 + 1e-12)):
                continue
        residual = wb @ u - wt
        key = (float(residual @ residual), float(np.abs(u).sum()))
        if best is None or key < best[:2]:
            best = (*key, u)
    assert best is not None  # every limited thruster at a bound is always a feasible face
    return best[2]


@dataclass(frozen=True, eq=False)
class Feasibility:
    """Can the thrusters hold a steady generalized force? u needed vs limits, per thruster."""

    tau: FloatArray
    u_required: FloatArray
    load: FloatArray  # |u_i| / u_max_i
    feasible: bool

    @property
    def margin(self) -> float:
        """1 - max load: the fraction of the most loaded thruster's range left over."""
        return float(1.0 - self.load.max())

    def describe(self, names: tuple[str, ...]) -> str:
        worst = int(np.argmax(self.load))
        verdict = "FEASIBLE" if self.feasible else "INFEASIBLE"
        parts = ", ".join(
            f"{n} {u:+.3f} N ({100 * lo:.0f} %)"
            for n, u, lo in zip(names, self.u_required, self.load, strict=True)
        )
        return (
            f"{verdict}: holding tau = {np.round(self.tau, 4).tolist()} needs {parts}; margin "
            f"{100 * self.margin:.0f} % (most loaded: {names[worst]})"
        )


def feasibility(cfg: AllocationConfig, tau_steady: ArrayLike) -> Feasibility:
    """Thrust needed to produce tau_steady (e.g. -d at the setpoint) against the limits."""
    tau = np.asarray(tau_steady, dtype=float)
    u = cfg.B_pinv @ tau
    if not np.allclose(cfg.B @ u, tau, atol=1e-9):
        raise ValueError(f"B cannot produce tau = {tau.tolist()} at all")
    load = np.abs(u) / cfg.limits
    return Feasibility(tau, u, load, bool(np.all(load <= 1.0)))
