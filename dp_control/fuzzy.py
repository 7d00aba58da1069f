"""Fuzzy approximation of the saturation deficit, eq (25)-(28).

B Delta_tau = omega*^T xi(e) + eps (eq 25) is approximated by omega_hat^T xi(e) + eps_hat and
subtracted in the control law (eq 27). Choices the paper leaves open, and why:
- input e = z2, the velocity error, each axis scaled by `scale` to about [-1, 1]: z2 is what the
  weight law (eq 26) multiplies anyway, and it grows exactly when the thrusters cannot follow;
- xi: per axis, L Gaussians exp(-(e_a - c_j)^2 / (2 width^2)) at centres c_j (default 5, evenly
  on [-1, 1], width 0.5 so neighbours overlap at ~0.6), concatenated: 3 L basis functions, each
  bounded by 1 as the proof needs;
- initial weights 0 and eps_hat = 0: no prior knowledge of the deficit.
Laws: omega_hat_i' = gamma_omega (z2_i xi - K3 omega_hat_i) (eq 26),
      eps_hat' = gamma_eps (z2 - K4 eps_hat) (eq 28);
with xi and z2 held over a sample these are linear with leakage and are integrated exactly,
so they are stable for any sample time. The leakage K3, K4 > 0 is what bounds the weights
(eq 33-34); eq (36) needs gamma_omega K3 > 0 and gamma_eps K4 > 0, checked here, and mu grows
with them. Defaults: gamma_omega = 2, K3 = 0.5, gamma_eps = 1, K4 = 1 (time constants
1 / (gamma K) of 1 s, slower than the 0.2-0.5 s of the position loop, so the adaptation does
not fight the backstepping law; ultimate weights |omega_hat| <= |z2| / K3).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.validation import positive, vector


@dataclass(frozen=True, eq=False)
class FuzzyConfig:
    gamma_omega: float = 2.0
    K3: float = 0.5
    gamma_eps: float = 1.0
    K4: float = 1.0
    centers: FloatArray = field(default_factory=lambda: np.linspace(-1.0, 1.0, 5))
    width: float = 0.5
    scale: FloatArray = field(default_factory=lambda: np.array([0.5, 0.5, 0.5]))

    def __post_init__(self) -> None:
        for name in ("gamma_omega", "K3", "gamma_eps", "K4", "width"):
            object.__setattr__(self, name, positive(f"fuzzy.{name}", getattr(self, name)))
        c = np.asarray(self.centers, float).reshape(-1)
        if c.size < 1 or not np.all(np.isfinite(c)):
            raise ValueError(f"fuzzy.centers must be finite numbers, got {c.tolist()}")
        object.__setattr__(self, "centers", c)
        sc = vector("fuzzy.scale", self.scale, 3)
        if not np.all(sc > 0):
            raise ValueError(f"fuzzy.scale must be > 0 per axis, got {sc.tolist()}")
        object.__setattr__(self, "scale", sc)

    @property
    def size(self) -> int:
        return 3 * self.centers.size


@dataclass(frozen=True, eq=False)
class FuzzyState:
    """omega_hat (3 L, 3): column i approximates output i; eps_hat (3,)."""

    omega: FloatArray
    eps: FloatArray


def initial_fuzzy(cfg: FuzzyConfig) -> FuzzyState:
    return FuzzyState(np.zeros((cfg.size, 3)), np.zeros(3))


def basis(cfg: FuzzyConfig, z2: ArrayLike) -> FloatArray:
    """xi(e), e = z2 / scale: per axis L Gaussians, concatenated. Shape (..., 3 L), in (0, 1]."""
    e = np.asarray(z2, float) / cfg.scale
    g = np.exp(-((e[..., :, None] - cfg.centers) ** 2) / (2.0 * cfg.width**2))
    return np.asarray(g.reshape((*e.shape[:-1], -1)))


def compensation(cfg: FuzzyConfig, state: FuzzyState, z2: ArrayLike) -> FloatArray:
    """omega_hat^T xi(z2) + eps_hat: the estimate of B Delta_tau subtracted in eq (27)."""
    xi = basis(cfg, z2)
    return np.asarray((xi[..., None, :] @ state.omega)[..., 0, :] + state.eps)


def update(cfg: FuzzyConfig, state: FuzzyState, z2: ArrayLike, dt: float) -> FuzzyState:
    """Eq (26) and (28) over dt with z2 (and so xi) held; exact solution of the linear laws."""
    z = np.asarray(z2, float)
    xi = basis(cfg, z)
    a = np.exp(-cfg.gamma_omega * cfg.K3 * dt)
    b = np.exp(-cfg.gamma_eps * cfg.K4 * dt)
    omega = a * state.omega + (1.0 - a) / cfg.K3 * (xi[..., :, None] * z[..., None, :])
    eps = b * state.eps + (1.0 - b) / cfg.K4 * z
    return FuzzyState(omega, eps)
