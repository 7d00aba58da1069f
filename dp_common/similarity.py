"""The paper's stability conditions for any vessel, by Froude similarity with its model.

The conditions of eq (11) and (18)-(19) (K0 > I/2, K1 > I/2, K2 > I, K0 > I) come from Young's
inequality with unit weights in the paper's SI units for CyberShip II: they are not scale-free
(K1 and K0 are rates [1/s], K2 a damping [kg/s]), so taken literally they would forbid any
full-scale DP bandwidth (a 5,000 t vessel with K1 > 0.5 1/s). Here they are checked on the
gains the same vessel would have at the paper's size: r = the vessel's length / CyberShip II's
(1.255 m), Froude scaling t ~ sqrt(r), m ~ r^3: a rate K scales to K sqrt(r), a damping K2 to
K2 r^-2.5. So for r = 1 (the paper's vessel, the default) the conditions are the paper's, and a
vessel's gains pass when the paper's would pass on a similar vessel of the paper's size.
"""

from __future__ import annotations

import math

PAPER_LENGTH_M = 1.255  # CyberShip II


def reference_scale(length_m: float) -> float:
    """r: the vessel's (model or full-scale) length over CyberShip II's."""
    if not (math.isfinite(length_m) and length_m > 0.0):
        raise ValueError(f"vessel length must be > 0 m, got {length_m!r}")
    return length_m / PAPER_LENGTH_M


def rate_bound(r: float) -> float:
    """What 1 [1/s] at the paper's size is for a vessel r times as long: 1 / sqrt(r)."""
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError(f"gains.reference_scale must be > 0, got {r!r}")
    return 1.0 / math.sqrt(r)


def damping_bound(r: float) -> float:
    """What 1 [kg/s] at the paper's size is for a vessel r times as long: r^2.5."""
    rate_bound(r)
    return float(r**2.5)


def said(r: float) -> str:
    """The rule's note when it is scaled (nothing for the paper's vessel)."""
    return "" if r == 1.0 else f" (Froude-scaled from the paper's model, r = {r:.4g})"
