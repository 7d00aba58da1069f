"""Is the controller fit for its sample rate? Each law's linearised sampled closed loop.

About station keeping (z1 = 0, nu = 0, the heading at its setpoint; the fuzzy weights at rest)
every law here is linear in the body-axis position error w = R^T z1 and nu, with states of its
own, and the vessel is the zero-order-hold discretisation `dp_common.sampled.zoh` of the
controller's model (what it believes; the true vessel is the plant's business). The loop
matrix F of x_k = [w_k, nu_k, law states, fuzzy states] is judged by
`dp_common.sampled.loop_problem` at several headings (R^T K1 R differs with psi when K1's
surge and sway entries differ). d_hat enters as a known input: the observer is exact for a
constant d and does not move the poles (docs/sampling.md).

- backstepping (eq 12-15): z2 = nu + K1' w, tau = -K2 z2 + D nu + M phi_dot with phi_dot =
  -K1' nu (linearised, K1' = R^T K1 R): tau = -K2 K1' w - (K2 + M K1' - D) nu;
- PID: the integral of the sample's error, zeta_k = zeta_k-1 + T w_k, tau = -Kp' w - Ki' zeta -
  Kd nu (Kp', Ki' rotated like K1; Kd in body axes);
- fuzzy (eq 25-28), when enabled: with xi held at xi(0) the weights' effect c = omega^T xi(0)
  obeys c_k+1 = a c_k + (1 - a) |xi(0)|^2 / K3 z2_k, a = exp(-gamma_omega K3 T), and eps_k+1 =
  b eps_k + (1 - b) / K4 z2_k, b = exp(-gamma_eps K4 T); tau loses c + eps (eq 27).
"""

from __future__ import annotations

import math

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.sampled import HEADINGS, loop_problem, rotated, zoh
from dp_control.backstepping import BacksteppingConfig
from dp_control.controller import ControllerConfig
from dp_control.fuzzy import FuzzyConfig, basis
from dp_control.pid import PidConfig


def loop_matrix(cfg: ControllerConfig, dt: float, psi: float = 0.0) -> FloatArray:
    """F of the linearised sampled loop of the controller at heading psi [rad], dt [s]."""
    law = cfg.law
    model = law.model  # type: ignore[attr-defined]
    ad, bd = zoh(model, dt)
    eye, zero = np.eye(3), np.zeros((3, 3))
    if isinstance(law, BacksteppingConfig):
        k1 = rotated(law.K1, psi)
        k_w, k_n = law.K2 @ k1, law.K2 + model.M @ k1 - model.D
        z_w = k1  # z2 = z_w w + nu
        own: list[list[FloatArray]] = []  # no states of its own
        tau_own: list[FloatArray] = []
    elif isinstance(law, PidConfig):
        kp, ki = rotated(np.diag(law.Kp), psi), rotated(np.diag(law.Ki), psi)
        k_w, k_n = kp + ki * dt, np.diag(law.Kd)  # zeta_k = zeta_k-1 + T w_k enters tau_k
        z_w = zero
        own = [[eye * dt, zero, eye]]  # zeta_k = zeta_k-1 + T w_k (row of the new state)
        tau_own = [ki]
    else:
        raise ValueError(f"no sampled-loop model for the law {type(law).__name__}")
    n_own = 3 * len(own)
    fuzzy = cfg.fuzzy
    n_fz = 6 if fuzzy is not None else 0
    n = 6 + n_own + n_fz
    # tau_k = -K s_k, s = [w, nu, own, c, eps]
    k_row = np.zeros((3, n))
    k_row[:, 0:3], k_row[:, 3:6] = k_w, k_n
    for i, gain in enumerate(tau_own):
        k_row[:, 6 + 3 * i : 9 + 3 * i] = gain
    if fuzzy is not None:
        k_row[:, 6 + n_own : 9 + n_own] = eye
        k_row[:, 9 + n_own : 12 + n_own] = eye
    f = np.zeros((n, n))
    f[0:6, :] = -bd @ k_row
    f[0:6, 0:6] += ad
    for i, row in enumerate(own):
        block = np.hstack(row)
        f[6 + 3 * i : 9 + 3 * i, 0:6] = block[:, 0:6]
        f[6 + 3 * i : 9 + 3 * i, 6 + 3 * i : 9 + 3 * i] = block[:, 6:9]
    if fuzzy is not None:
        a, b, weight_gain = _fuzzy_rates(fuzzy, dt)
        z2 = np.zeros((3, n))
        z2[:, 0:3], z2[:, 3:6] = z_w, eye
        c, e = 6 + n_own, 9 + n_own
        f[c : c + 3, :] = (1.0 - a) * weight_gain * z2
        f[c : c + 3, c : c + 3] += a * eye
        f[e : e + 3, :] = (1.0 - b) / fuzzy.K4 * z2
        f[e : e + 3, e : e + 3] += b * eye
    return f


def _fuzzy_rates(fuzzy: FuzzyConfig, dt: float) -> tuple[float, float, float]:
    """(a, b, |xi(0)|^2 / K3) of the linearised weight and eps laws over dt."""
    xi0 = basis(fuzzy, np.zeros(3))
    a = math.exp(-fuzzy.gamma_omega * fuzzy.K3 * dt)
    b = math.exp(-fuzzy.gamma_eps * fuzzy.K4 * dt)
    return a, b, float(xi0 @ xi0) / fuzzy.K3


def sampled_loop_problem(cfg: ControllerConfig, rate_hz: float) -> str | None:
    """Why the controller is not fit for rate_hz (dp_common.sampled's rules), or None."""
    dt = 1.0 / rate_hz
    law = "backstepping" if isinstance(cfg.law, BacksteppingConfig) else "pid"
    parts = law + (" + fuzzy" if cfg.fuzzy is not None else "")
    for psi in HEADINGS:
        what = f"{parts}, linearised at heading {math.degrees(psi):g} deg"
        problem = loop_problem(loop_matrix(cfg, dt, psi), rate_hz, what)
        if problem is not None:
            return problem
    return None
