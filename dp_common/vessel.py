"""The vessel model M, D of eq (2), (5)-(6): what the plant integrates and what the control side
believes (the two may differ; the scenario's `vessel` and `model` sections).

The paper's D(v) = -diag(d11, d22, d33) holds the (negative) hydrodynamic derivatives; here D
is the positive damping matrix, so the damping force is -D nu, as in eq (2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.validation import matrix3, require_positive_definite, require_positive_semidefinite

# Paper, CyberShip II: M = diag(m11, m22, m33), D = diag(d11, d22, d33) (eq 5-6).
CS2_M_DIAG = (25.8, 33.8, 2.76)
CS2_D_DIAG = (2.0, 7.0, 0.5)


@dataclass(frozen=True, eq=False)
class VesselModel:
    """Rigid-body + added mass M (symmetric positive definite) and linear damping D, both 3x3.

    Accepts 3 diagonal entries, 9 row-major entries or a 3x3 matrix for each.
    """

    M: FloatArray = field(default_factory=lambda: np.diag(CS2_M_DIAG))
    D: FloatArray = field(default_factory=lambda: np.diag(CS2_D_DIAG))
    M_inv: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = matrix3("M", self.M)
        d = matrix3("D", self.D)
        require_positive_definite("M", m)
        require_positive_semidefinite("D", d)
        object.__setattr__(self, "M", m)
        object.__setattr__(self, "D", d)
        object.__setattr__(self, "M_inv", np.linalg.inv(m))
