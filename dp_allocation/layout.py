"""Allocation for any thruster layout: fixed, tunnel and azimuth thrusters, solved every sample.

Two methods (`allocation.method`), both from where the thrusters are now (their delivered thrust
and angle: the plant's feedback) over the next sample period dt:

- 'pinv': the weighted pseudo-inverse of the extended thrust configuration B_e (an azimuth as
  its (Fx, Fy) pair; Fossen 2021, eq 11.50-11.56): f = W^-1 B_e^T (B_e W^-1 B_e^T)^-1 tau, each
  azimuth then pointed along its f (the nearest allowed angle) and every thrust clipped to its
  limits. The baseline: no slew bound, no priority; the plant's slew and lag do the rest.
- 'constrained': a quadratic programme solved every sample (DAQP, a dual active-set solver for
  small dense problems, PyPI `daqp`):

      min  sum_i c_i |f_i|^2 + s^T Q s     subject to   B_e f + s = tau,

  each fixed or tunnel thruster's T_i within [-astern, ahead] and within its rate limit of the
  delivered thrust; each azimuth's f_i = (Fx, Fy) within the wedge of directions it can reach
  in dt at its slew rate from its present angle (cut by its angle range and its forbidden
  sectors), and within its thrust limit (an inner polygon of the circle, edges every <= 11.25
  deg of the wedge, so |f_i| <= T_max always holds). Which way an azimuth pushes (ahead along
  its angle, or astern if it can) is chosen before the solve from the pseudo-inverse's wish:
  the side with less turning, so the wedge is convex. c_i = 1.11 / sqrt(T_max,i): the least-
  squares fit of |T|^1.5 (a propeller's power) by c T^2 on [0, T_max]. The slack s takes what
  the thrusters cannot give; Q = SLACK_WEIGHT * priority_j * (the full-thrust cost) /
  capacity_j^2 per degree of freedom j, so a shortfall costs far more than thrust (the
  demand is met to ~1e-8 of the capacity when it can be) and `allocation.weights` (X, Y, N)
  say what gives first when it cannot: [1, 1, 1] shares the relative shortfall alike; with
  [1, 1, 100] the yaw moment keeps its demand to ~2 % while surge gives ten times more or
  (the priority is a weighted trade, not a strict order; test_layout.py measures it).
An idle azimuth (no thrust asked of it) still turns towards the pseudo-inverse's wish within
its slew bound, so it is ready when thrust is needed. A thruster that is not available (failed)
gives nothing and the others take its share.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import daqp
import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.thrusters import (
    Thruster,
    configuration_rank,
    extended_matrix,
    thrust_matrix,
    wrap,
)

LAYOUT_METHODS = ("pinv", "constrained")
SLACK_WEIGHT = 1e8  # a shortfall of the whole capacity costs this many times full thrust
POLYGON_STEP = math.pi / 16  # the thrust circle's edges within a wedge
WEDGE_MAX = 0.49 * math.pi  # half-width of the largest wedge (convex: below pi / 2)
EDGE = 1e-6  # rad kept from a forbidden sector's edge (the sector includes its edges)
IDLE = 1e-9  # |f| below this fraction of T_max: the azimuth gives no thrust
EQUALITY = 5  # DAQP's sense of an equality row
POWER_FIT = 5.0 / 4.5  # argmin_c int_0^M (t^1.5 - c t^2)^2 dt = (5 / 4.5) / sqrt(M)


@dataclass(frozen=True, eq=False)
class LayoutConfig:
    """A thruster layout to allocate for: the thrusters (each with its limits), the method and
    the priorities (X, Y, N) of the demand when it cannot be met."""

    thrusters: tuple[Thruster, ...]
    method: str = "constrained"
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    B_e: FloatArray = field(init=False, repr=False)
    slots: tuple[slice, ...] = field(init=False, repr=False)  # each thruster's columns of B_e
    cost: FloatArray = field(init=False, repr=False)  # c_i per column of B_e
    slack: FloatArray = field(init=False, repr=False)  # Q's diagonal
    capacity: FloatArray = field(init=False, repr=False)  # the most |tau_j| the layout gives

    def __post_init__(self) -> None:
        if self.method not in LAYOUT_METHODS:
            raise ValueError(
                f"allocation method for a thruster layout must be one of {list(LAYOUT_METHODS)},"
                f" got {self.method!r}"
            )
        names = [t.name for t in self.thrusters]
        if len(set(names)) != len(names):
            raise ValueError(f"thrusters: names must be unique, got {names}")
        unlimited = [t.name for t in self.thrusters if not math.isfinite(t.max_thrust_N)]
        if unlimited:
            raise ValueError(
                f"thrusters {unlimited}: max_thrust_N is needed (finite) for the "
                f"{self.method!r} allocation (its cost and limits are per thruster)"
            )
        rank = configuration_rank(self.thrusters)
        if rank < 3:
            raise ValueError(
                f"thrusters {names}: the thrust configuration has rank {rank} < 3: this layout "
                "cannot give surge, sway and yaw independently (check the kinds, angles and "
                "lever arms)"
            )
        w = tuple(float(x) for x in self.weights)
        if len(w) != 3 or not all(math.isfinite(x) and x > 0.0 for x in w):
            raise ValueError(
                f"allocation weights must be 3 finite numbers > 0, got {self.weights!r}"
            )
        object.__setattr__(self, "weights", w)
        b_e = extended_matrix(self.thrusters)
        slots, start = [], 0
        for t in self.thrusters:
            width = 2 if t.rotates else 1
            slots.append(slice(start, start + width))
            start += width
        biggest = np.array([max(t.max_thrust_N, t.astern_N) for t in self.thrusters])
        widths = [s.stop - s.start for s in slots]
        per_column = np.repeat(POWER_FIT / np.sqrt(biggest), widths)
        full_cost = float(np.sum(POWER_FIT * biggest**1.5))
        capacity = np.abs(b_e) @ np.repeat(biggest, widths)  # the most each DOF can get
        object.__setattr__(self, "B_e", b_e)
        object.__setattr__(self, "slots", tuple(slots))
        object.__setattr__(self, "cost", per_column)
        object.__setattr__(self, "capacity", capacity)
        object.__setattr__(
            self,
            "slack",
            SLACK_WEIGHT * np.asarray(w) * full_cost / np.maximum(capacity, 1e-12) ** 2,
        )

    @property
    def thruster_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)


@dataclass(frozen=True, eq=False)
class ThrusterState:
    """The thrusters as they are: delivered thrust [N] and angle [rad] each (n,), and which are
    available (a failed one is not)."""

    thrust: FloatArray
    angle: FloatArray
    available: FloatArray  # bool (n,)

    @staticmethod
    def initial(thrusters: Sequence[Thruster]) -> ThrusterState:
        n = len(thrusters)
        return ThrusterState(
            np.zeros(n), np.array([t.line for t in thrusters]), np.ones(n, dtype=bool)
        )


@dataclass(frozen=True, eq=False)
class LayoutAllocation:
    """What to command: thrust [N] and angle [rad] per thruster (n,); tau_achieved = B(angle)
    thrust; slack = tau - tau_achieved as the solver saw it; saturated: the demand not met."""

    thrust: FloatArray
    angle: FloatArray
    tau_achieved: FloatArray
    slack: FloatArray
    saturated: bool
    iterations: int = 0


def allocate_layout(
    cfg: LayoutConfig, tau: ArrayLike, now: ThrusterState, dt: float
) -> LayoutAllocation:
    """Thrust and angle per thruster for the demand tau [N, N, N m] over the next dt [s]."""
    t = np.asarray(tau, dtype=float)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ValueError(f"tau must be 3 finite numbers, got {np.asarray(tau).tolist()}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be > 0, got {dt!r}")
    wish = _pseudo_inverse(cfg, t, now.available)
    if cfg.method == "pinv":
        return _from_wish(cfg, t, wish, now)
    return _solve(cfg, t, wish, now, dt)


def _pseudo_inverse(cfg: LayoutConfig, tau: FloatArray, available: FloatArray) -> FloatArray:
    """f = W^-1 B_e^T (B_e W^-1 B_e^T)^+ tau over the available thrusters' columns."""
    mask = np.concatenate(
        [np.full(s.stop - s.start, bool(a)) for s, a in zip(cfg.slots, available, strict=True)]
    )
    w_inv = np.where(mask, 1.0 / cfg.cost, 0.0)
    b = cfg.B_e
    f: FloatArray = w_inv * (b.T @ (np.linalg.pinv((b * w_inv) @ b.T) @ tau))
    return f


def _from_wish(
    cfg: LayoutConfig, tau: FloatArray, wish: FloatArray, now: ThrusterState
) -> LayoutAllocation:
    thrust, angle = np.zeros(len(cfg.thrusters)), now.angle.astype(float).copy()
    for i, (th, s) in enumerate(zip(cfg.thrusters, cfg.slots, strict=True)):
        if not now.available[i]:
            continue
        if th.rotates:
            fx, fy = wish[s]
            magnitude = math.hypot(fx, fy)
            if magnitude > IDLE * th.max_thrust_N:
                angle[i], sign = _pointing(th, float(now.angle[i]), math.atan2(fy, fx))
                thrust[i] = sign * magnitude
        else:
            thrust[i] = wish[s][0]
        thrust[i] = min(max(thrust[i], -th.astern_N), th.max_thrust_N)
    achieved = thrust_matrix(cfg.thrusters, angle) @ thrust
    slack = tau - achieved
    return LayoutAllocation(thrust, angle, achieved, slack, _short(cfg, slack))


def _pointing(th: Thruster, now: float, direction: float) -> tuple[float, float]:
    """The angle (nearest allowed, continuous from now) and sign to push along direction."""
    ahead = now + wrap(direction - now)
    if th.astern_N > 0.0 and abs(wrap(direction - now)) > math.pi / 2:
        astern = now + wrap(direction + math.pi - now)
        return _nearest_allowed(th, now, astern), -1.0
    return _nearest_allowed(th, now, ahead), 1.0


def _nearest_allowed(th: Thruster, now: float, target: float) -> float:
    low, high = _reachable(th, now, abs(target - now) + 1e-12)
    return min(max(target, low), high)


def _reachable(th: Thruster, now: float, turn: float) -> tuple[float, float]:
    """The angles [low, high] (continuous around now) reachable by turning at most `turn`,
    within the angle range and not through a forbidden sector."""
    low, high = now - turn, now + turn
    if th.angle_range is not None:
        low, high = max(low, th.angle_range[0]), min(high, th.angle_range[1])
    for start, end in th.forbidden:
        low = max(low, now - (now - end) % (2.0 * math.pi) + EDGE)
        high = min(high, now + (start - now) % (2.0 * math.pi) - EDGE)
    return low, high


def _solve(
    cfg: LayoutConfig, tau: FloatArray, wish: FloatArray, now: ThrusterState, dt: float
) -> LayoutAllocation:
    n_f = cfg.B_e.shape[1]
    upper, lower = np.zeros(n_f + 3), np.zeros(n_f + 3)
    upper[n_f:], lower[n_f:] = np.inf, -np.inf  # the slack
    rows: list[FloatArray] = [np.concatenate([cfg.B_e[j], np.eye(3)[j]]) for j in range(3)]
    row_up, row_low, sense = list(tau), list(tau), [EQUALITY] * 3
    signs, windows = np.ones(len(cfg.thrusters)), []
    for i, (th, s) in enumerate(zip(cfg.thrusters, cfg.slots, strict=True)):
        a0 = float(now.angle[i])
        if not now.available[i]:
            upper[s], lower[s] = 0.0, 0.0
            windows.append((a0, a0, a0))
            continue
        if not th.rotates:
            step = th.rate_limit_N_s * dt
            upper[s] = min(th.max_thrust_N, float(now.thrust[i]) + step)
            lower[s] = max(-th.astern_N, float(now.thrust[i]) - step)
            if lower[s][0] > upper[s][0]:  # delivered beyond a limit: the limit first
                lower[s], upper[s] = -th.astern_N, th.max_thrust_N
            windows.append((a0, a0, a0))
            continue
        fx, fy = wish[s]
        target, sign = _pointing(th, a0, math.atan2(fy, fx)) if math.hypot(fx, fy) > (
            IDLE * th.max_thrust_N) else (a0, 1.0)  # fmt: skip
        signs[i] = sign
        low, high = _window(th, a0, target, dt)
        windows.append((low, high, min(max(target, low), high)))
        limit = th.max_thrust_N if sign > 0 else th.astern_N
        upper[s], lower[s] = limit, -limit
        for row, bound in _wedge(low, high, sign, limit):
            full = np.zeros(n_f + 3)
            full[s] = row
            rows.append(full)
            row_up.append(bound)
            row_low.append(-np.inf)
            sense.append(0)
    h = np.diag(2.0 * np.concatenate([cfg.cost, cfg.slack]))
    a = np.vstack(rows)
    x, _, flag, info = daqp.solve(
        h,
        np.zeros(n_f + 3),
        a,
        np.concatenate([upper, row_up]),
        np.concatenate([lower, row_low]),
        np.concatenate([np.zeros(n_f + 3, dtype=np.int32), np.array(sense, dtype=np.int32)]),
    )
    if flag < 1:  # not solved (never seen; the problem is always feasible): the baseline
        return _from_wish(cfg, tau, wish, now)
    thrust, angle = np.zeros(len(cfg.thrusters)), now.angle.astype(float).copy()
    for i, (th, s) in enumerate(zip(cfg.thrusters, cfg.slots, strict=True)):
        if not th.rotates:
            thrust[i] = x[s][0]
            continue
        fx, fy = x[s]
        magnitude = math.hypot(fx, fy)
        low, high, idle_angle = windows[i]
        if magnitude > IDLE * th.max_thrust_N:
            direction = math.atan2(fy, fx) + (math.pi if signs[i] < 0 else 0.0)
            angle[i] = min(max(now.angle[i] + wrap(direction - now.angle[i]), low), high)
            thrust[i] = signs[i] * magnitude
        else:
            angle[i] = idle_angle
    achieved = thrust_matrix(cfg.thrusters, angle) @ thrust
    slack = tau - achieved
    return LayoutAllocation(
        thrust, angle, achieved, slack, _short(cfg, slack), int(info.get("iterations", 0))
    )


def _window(th: Thruster, now: float, target: float, dt: float) -> tuple[float, float]:
    """The angles the azimuth may take this sample: within its slew from now, at most
    WEDGE_MAX either side of a centre moved towards the target (a fast azimuth turns at once)."""
    turn = th.slew_rate * dt
    low, high = _reachable(th, now, turn)
    if turn <= WEDGE_MAX:
        return low, high
    if high - low > 2 * WEDGE_MAX:
        centre = min(max(target, low + WEDGE_MAX), high - WEDGE_MAX)
    else:
        centre = 0.5 * (low + high)
    return max(low, centre - WEDGE_MAX), min(high, centre + WEDGE_MAX)


def _wedge(low: float, high: float, sign: float, limit: float) -> list[tuple[FloatArray, float]]:
    """Rows (r, b) with r . f <= b: f between the directions low and high (turned by pi when
    pushing astern) and |f| <= limit (an inner polygon)."""
    shift = 0.0 if sign > 0 else math.pi
    lo, hi = low + shift, high + shift
    rows = [
        (np.array([math.sin(lo), -math.cos(lo)]), 0.0),  # left of the low ray: n . f >= 0
        (np.array([-math.sin(hi), math.cos(hi)]), 0.0),  # right of the high ray
    ]
    width = hi - lo
    pieces = max(1, math.ceil(width / POLYGON_STEP))
    step = width / pieces
    reach = limit * math.cos(step / 2.0)  # its corners on the circle
    for k in range(pieces + 1):
        theta = lo + k * step
        rows.append((np.array([math.cos(theta), math.sin(theta)]), reach))
    return rows


def _short(cfg: LayoutConfig, slack: FloatArray) -> bool:
    """Is the demand not met (beyond the solver's tolerance, relative to the capacity)?"""
    return bool(np.any(np.abs(slack) > 1e-6 * np.maximum(cfg.capacity, 1e-12)))
