"""Declare a NodeContract's parameters on a node; every change goes through the core's checks.

A change that the config dataclass rejects is refused with its message and the old value stays
(unlike a callback that reports success and drops the value).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from dp_common.params import NodeContract, ParamSpec

T = TypeVar("T")


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(
        description=spec.description + ("" if spec.read_only else " (tunable at run time)"),
        read_only=spec.read_only,
    )
    if spec.min_value is not None or spec.max_value is not None:
        lo = -math.inf if spec.min_value is None else spec.min_value
        hi = math.inf if spec.max_value is None else spec.max_value
        if isinstance(spec.default, int) and not isinstance(spec.default, bool):
            big = 2**63 - 1  # an open end of an integer range (int64)
            d.integer_range = [
                IntegerRange(
                    from_value=int(lo) if math.isfinite(lo) else -big,
                    to_value=int(hi) if math.isfinite(hi) else big,
                    step=1,
                )
            ]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    return d


def widened(spec: ParamSpec, given: Parameter) -> Parameter:
    """`given` as a double (array) when the spec's default is one and it holds integers (a
    params file's `[2, 2, 2]` or `20` where gains or metres go), else unchanged."""
    d = spec.default
    value = given.value
    if isinstance(d, float) and isinstance(value, int) and not isinstance(value, bool):
        return Parameter(given.name, Parameter.Type.DOUBLE, float(value))
    floats = isinstance(d, list | tuple) and all(isinstance(x, float) for x in d)
    if (
        floats
        and given.type_ == Parameter.Type.INTEGER_ARRAY
        and not any(isinstance(x, bool) for x in value)
    ):
        return Parameter(given.name, Parameter.Type.DOUBLE_ARRAY, [float(x) for x in value])
    return given


class ParameterBridge(Generic[T]):
    """Holds the current validated settings of a node; on_change runs after an accepted change."""

    def __init__(
        self, node: Node, contract: NodeContract[T], on_change: Callable[[T], None] | None = None
    ) -> None:
        self._contract = contract
        self._on_change = on_change
        self._log = node.get_logger()
        self._names = {s.name for s in contract.specs}
        overrides = node._parameter_overrides  # the params file's and -p values, by name
        for spec in contract.specs:
            given = overrides.get(spec.name)
            if given is not None:  # an integer (array) where a float (array) is meant: 2 -> 2.0
                overrides[spec.name] = widened(spec, given)
            node.declare_parameter(spec.name, spec.default, descriptor(spec))
        self.values: dict[str, Any] = {
            s.name: node.get_parameter(s.name).value for s in contract.specs
        }
        self.settings: T = contract.validated(self.values)
        self._pending: tuple[dict[str, Any], T] | None = None
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        ours = [p for p in params if p.name in self._names]
        if not ours:
            return SetParametersResult(successful=True)
        candidate = dict(self.values)
        candidate.update({p.name: p.value for p in ours})
        try:  # the same checks as a scenario's (choices, ranges, the core's config)
            settings = self._contract.validated(candidate)
        except (ValueError, TypeError) as exc:
            names = ", ".join(p.name for p in ours)
            self._log.warning(f"refused parameter change {names}: {exc}")
            return SetParametersResult(successful=False, reason=f"{names}: {exc}")
        self._pending = (candidate, settings)
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        if self._pending is None or not any(p.name in self._names for p in params):
            return
        self.values, self.settings = self._pending
        self._pending = None
        if self._on_change is not None:
            self._on_change(self.settings)
