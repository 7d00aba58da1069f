"""The allocator node's parameter contract and the builder of its core config (ROS-free).

Thruster geometry as the control side models it, with the limits the allocator plans with
(these may differ from the physical limits the plant enforces).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from dp_allocation.allocation import METHODS, AllocationConfig
from dp_allocation.layout import LAYOUT_METHODS, LayoutConfig
from dp_common.params import (
    STRANGER_SPEC,
    WINDOW_SPEC,
    ChainInputs,
    NodeContract,
    ParamSpec,
    chain_inputs,
    default_of,
    flat,
    thruster_specs,
    thrusters_from,
)
from dp_common.validation import vector


@dataclass(frozen=True)
class AllocatorSettings(ChainInputs):
    config: AllocationConfig | LayoutConfig  # the paper's B^-1 family, or any layout
    publish_allocated: bool  # B u on thrust/allocated, for an observer fed what was sent


def build(v: Mapping[str, Any]) -> AllocatorSettings:
    method = str(v["allocation.method"])
    weights = tuple(vector("allocation.weights", v["allocation.weights"], 3))
    kind = LayoutConfig if method in LAYOUT_METHODS else AllocationConfig
    cfg = kind(thrusters_from(v), method, weights)
    return AllocatorSettings(cfg, bool(v["publish_allocated"]), **chain_inputs(v))


ALLOCATOR = NodeContract(
    "allocator",
    (
        *thruster_specs("allocation limit (may differ from the physical one)"),
        WINDOW_SPEC,
        STRANGER_SPEC,
        ParamSpec(
            "allocation.weights",
            flat(default_of(AllocationConfig, "weights")),
            "qp / constrained priorities on X, Y, N (e.g. [1, 1, 10]: heading first)",
            read_only=False,
        ),
        ParamSpec(
            "allocation.method",
            default_of(AllocationConfig, "method"),
            "clip (eq 22 per thruster), scale (keep direction), qp (box least squares): fixed "
            "thrusters; pinv (extended pseudo-inverse) or constrained (a QP every sample): any "
            "layout, azimuths included",
            read_only=False,
            choices=(*METHODS, *LAYOUT_METHODS),
        ),
        ParamSpec(
            "publish_allocated",
            False,
            "publish B u on thrust/allocated (for an observer with thrust_source 'allocated')",
        ),
    ),
    build,
)
