"""The vessel sampled with a zero-order hold, and when a sampled loop is fit for its rate.

A DP law designed in continuous time (the paper's proof is continuous) runs on samples: the
thrust computed from sample k is held over [t_k, t_k+1]. Linearised about station keeping
(nu = 0, the heading at its setpoint, so R(psi) is constant and eta_dot = R nu), the vessel is
    w_dot = nu,  M nu_dot = tau - D nu          (w: the position error in body axes)
and its exact discretisation x_k+1 = Ad x_k + Bd tau_k, x = [w, nu], is `zoh`. A law that is
linear there, tau_k = -G [w_k, nu_k, its own states], closes the loop x_k+1 = F x_k; the law
supplies F (dp_control.sampling). `loop_problem` judges F by two rules (docs/sampling.md):

1. stable: every pole z of F inside the unit circle, |z| < 1;
2. within the sample rate: every pole in the right half of the unit disc, Re z > 0. A pole
   with Re z <= 0 is a mode that reverses sign from one sample to the next (or nearly): the
   law reacts faster than the samples it sees, and the thrusters would be reversed at the
   sample rate. A continuous design sampled fast enough has no such mode (e^{sT} has
   Re > 0 whenever |Im s| T < pi/2), so the paper's continuous proof says nothing about it.

ROS-free; numpy only (the matrix exponential by scaling and squaring).
"""

from __future__ import annotations

import math

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.vessel import VesselModel

# headings the linearisation is taken at [rad]: R(psi)^T K R(psi) differs with psi when K's
# surge and sway entries differ; psi and psi + pi (and -psi) give the same loop
HEADINGS = tuple(math.radians(a) for a in (0.0, 30.0, 60.0, 90.0))
NEAR_ZERO = 1e-9  # a pole this small has no direction (a deadbeat mode)


def expm(a: FloatArray) -> FloatArray:
    """exp(a) of a square matrix: scaling and squaring with a Taylor series (norm <= 1/2 after
    scaling; 20 terms give double precision)."""
    a = np.asarray(a, dtype=float)
    norm = float(np.linalg.norm(a, 1))
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    x = a / 2.0**squarings
    term = np.eye(len(a))
    result = np.eye(len(a))
    for k in range(1, 21):
        term = term @ x / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def zoh(model: VesselModel, dt: float) -> tuple[FloatArray, FloatArray]:
    """(Ad (6, 6), Bd (6, 3)) of the linearised vessel x = [w, nu] held over dt [s]."""
    m_inv = model.M_inv
    a = np.zeros((9, 9))
    a[0:3, 3:6] = np.eye(3)
    a[3:6, 3:6] = -m_inv @ model.D
    a[3:6, 6:9] = m_inv
    e = expm(a * dt)
    return e[:6, :6], e[:6, 6:9]


def rotated(k: FloatArray, psi: float) -> FloatArray:
    """R(psi)^T K R(psi): an earth-frame gain seen in body axes at heading psi."""
    c, s = math.cos(psi), math.sin(psi)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(r.T @ k @ r)


def loop_problem(f: FloatArray, rate_hz: float, what: str) -> str | None:
    """Why the sampled closed loop F at rate_hz breaks rule 1 or 2, or None. what: the law and
    the linearisation (for the message)."""
    poles = np.linalg.eigvals(f)
    radius = float(np.max(np.abs(poles)))
    if radius >= 1.0:
        return (
            f"the sampled closed loop at {rate_hz:g} Hz ({what}) is unstable: its largest pole "
            f"has |z| = {radius:.4g} >= 1"
        )
    sign_changing = [z for z in poles if abs(z) > NEAR_ZERO and z.real <= 0.0]
    if sign_changing:
        worst = min(sign_changing, key=lambda z: z.real)
        return (
            f"the loop is faster than {rate_hz:g} Hz can carry ({what}): a pole at z = "
            f"{worst.real:.3g}{worst.imag:+.3g}j reverses the thrust from one sample to the "
            "next (every pole needs Re z > 0)"
        )
    return None
