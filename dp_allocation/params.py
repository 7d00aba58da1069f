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
from dp_common.validation import positive, vector


@dataclass(frozen=True)
class AllocatorSettings(ChainInputs):
    config: AllocationConfig | LayoutConfig  # the paper's B^-1 family, or any layout
    publish_allocated: bool  # B u on thrust/allocated, for an observer fed what was sent
    thrust_feedback: bool = False  # allocate from the plant's thrust/feedback (a layout)
    rate_hz: float = 100.0  # the loop's rate: one period is what an azimuth may turn
    command_udp: tuple[str, int] | None = None  # send the commands as UDP datagrams there


def build(v: Mapping[str, Any]) -> AllocatorSettings:
    method = str(v["allocation.method"])
    weights = tuple(vector("allocation.weights", v["allocation.weights"], 3))
    kind = LayoutConfig if method in LAYOUT_METHODS else AllocationConfig
    cfg = kind(thrusters_from(v), method, weights)
    feedback = bool(v["thrust_feedback"])
    if isinstance(cfg, LayoutConfig) and not feedback:
        raise ValueError(
            f"allocation method {method!r} starts every sample from where the thrusters are: "
            "it needs thrust_feedback true (and the plant's thrust_feedback, which publishes it)"
        )
    return AllocatorSettings(
        cfg,
        bool(v["publish_allocated"]),
        feedback,
        positive("rate_hz", v["rate_hz"]),
        udp_target("command_udp", str(v["command_udp"])),
        **chain_inputs(v),
    )


def udp_target(name: str, text: str) -> tuple[str, int] | None:
    """ "HOST:PORT" (or PORT: the loopback address) as (host, port); "" None; ValueError naming
    the parameter otherwise."""
    if not text:
        return None
    host, _, port = text.rpartition(":")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"{name}: expected HOST:PORT with a port 1-65535, got {text!r}")
    return host or "127.0.0.1", int(port)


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
            "thrust_feedback",
            False,
            "allocate each sample from the plant's thrust/feedback (what each thruster delivers, "
            "its angle, which work): needed by pinv and constrained",
        ),
        ParamSpec(
            "rate_hz",
            100.0,
            "the loop's sample rate [Hz], the plant's: one period is what an azimuth may turn "
            "and a thrust may change by its rate",
            True,
            1.0,
            1000.0,
        ),
        ParamSpec(
            "command_udp",
            "",
            "HOST:PORT: send each command as the UDP command datagram there instead of on "
            "thrust/command (dp_common/command_datagram.py; the vessel's commands_udp bridge)",
        ),
        ParamSpec(
            "publish_allocated",
            False,
            "publish B u on thrust/allocated (for an observer with thrust_source 'allocated')",
        ),
    ),
    build,
)
