"""The observer node's parameter contract and the builder of its core config (ROS-free)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dp_common.params import (
    NodeContract,
    ParamSpec,
    default_of,
    diagonal,
    vessel_model,
    vessel_specs,
)
from dp_observer.observer import ObserverConfig

# The observer's thrust input: what the plant applied (eq 24, B tau_p), what the allocator sent
# to the thrusters (B u: eq 24 as a vessel without thrust measurement has it), or what the
# controller asked for before any saturation (eq 8, B tau_c). The topic table maps each to its
# topic.
THRUST_SOURCES = ("applied", "allocated", "commanded")


@dataclass(frozen=True, eq=False)
class ObserverSettings:
    config: ObserverConfig | None  # None: disabled, d_hat = 0
    thrust_source: str


def build(v: Mapping[str, Any]) -> ObserverSettings:
    cfg = (
        ObserverConfig(np.asarray(v["gains.K0"], float), vessel_model(v)) if v["enabled"] else None
    )
    return ObserverSettings(cfg, str(v["thrust_source"]))


OBSERVER = NodeContract(
    "observer",
    (
        *vessel_specs("modelled"),
        ParamSpec(
            "gains.K0",
            diagonal(default_of(ObserverConfig, "K0")),
            "observer gain K0 (eq 7-8): 3 diag or 9 entries",
            read_only=False,
        ),
        ParamSpec("enabled", True, "false: publish d_hat = 0 (controller without observer)"),
        ParamSpec(
            "thrust_source",
            "applied",
            "applied: B tau_p from thrust/applied (eq 24); allocated: B u from thrust/allocated"
            " (eq 24 without a thrust measurement); commanded: control/wrench (eq 8)",
            choices=THRUST_SOURCES,
        ),
    ),
    build,
)
