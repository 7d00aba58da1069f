"""Thrust allocation u = B^-1 tau (eq 15's B^-1) with thruster limits (eq 21-22).

Methods:
- 'clip': solve B u = tau, then clip each thruster on its own (eq 22 taken literally). Simple,
  but it changes the direction of the achieved force when any thruster saturates.
- 'scale': solve, then scale the whole vector by one factor so the most loaded thruster sits at
  its limit: the achieved force keeps the demanded direction, only shorter.
For a non-square B (more thrusters than DOF) the unsaturated solution is the minimum-norm one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from dp_hil.frames import FloatArray
from dp_hil.validation import one_of
from dp_plant.thrusters import CS2_THRUSTERS, Thruster, saturate, thrust_limits, thrust_matrix

METHODS = ("clip", "scale")
# B with a condition number above this is rejected: allocation would amplify noise wildly.
MAX_CONDITION = 1e6


@dataclass(frozen=True, eq=False)
class AllocationConfig:
    """Thruster set (geometry and allocation limits) and the saturation method."""

    thrusters: tuple[Thruster, ...] = CS2_THRUSTERS
    method: str = "clip"
    B: FloatArray = field(init=False, repr=False)
    B_pinv: FloatArray = field(init=False, repr=False)
    limits: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        one_of("allocation method", self.method, METHODS)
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
    saturated: bool


def allocate(cfg: AllocationConfig, tau: ArrayLike) -> Allocation:
    """Thruster forces for the generalized force demand tau [N, N, N m], within the limits."""
    t = np.asarray(tau, dtype=float)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ValueError(f"tau must be 3 finite numbers, got {np.asarray(tau).tolist()}")
    u0 = cfg.B_pinv @ t
    load = np.abs(u0) / cfg.limits
    peak = float(load.max())
    if peak <= 1.0:
        u = u0
    elif cfg.method == "clip":
        u = saturate(u0, cfg.limits)
    else:
        u = u0 / peak
    return Allocation(u, u0, cfg.B @ u, peak > 1.0)
