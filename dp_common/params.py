"""ROS-free parameter specs: name, default, description, range, and whether it is tunable live.

The rclpy side (`dp_hil.ros.param_bridge`) declares these on a node and routes every change through
the core's config validation.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

ParamValue = bool | int | float | str | list[float] | list[str]
T = TypeVar("T")


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter. read_only: fixed after start (vessel geometry); else tunable live."""

    name: str
    default: ParamValue
    description: str
    read_only: bool = True
    min_value: float | None = None
    max_value: float | None = None


@dataclass(frozen=True)
class NodeContract(Generic[T]):
    """A node's parameters and the function that turns their values into validated settings."""

    node_name: str
    specs: tuple[ParamSpec, ...]
    build: Callable[[Mapping[str, Any]], T]

    def defaults(self) -> dict[str, Any]:
        return {s.name: s.default for s in self.specs}

    def culprits(self, values: Mapping[str, Any]) -> list[str]:
        """Parameters whose own value makes `values` invalid: resetting one alone fixes it."""
        found = []
        for spec in self.specs:
            if values.get(spec.name, spec.default) == spec.default:
                continue
            try:
                self.build({**values, spec.name: spec.default})
            except (ValueError, TypeError):
                continue
            found.append(spec.name)
        return found

    def validated(self, values: Mapping[str, Any]) -> T:
        """build(values), with the offending parameter names in front of the error."""
        try:
            return self.build(values)
        except (ValueError, TypeError) as exc:
            names = self.culprits(values)
            prefix = f"parameter {', '.join(names)}: " if names else ""
            raise ValueError(f"{self.node_name}: {prefix}{exc}") from exc

    def settings(self, overrides: Mapping[str, Any] | None = None) -> T:
        """Settings from the defaults updated with overrides (unknown names are an error)."""
        values = self.defaults()
        for name, value in (overrides or {}).items():
            if name not in values:
                raise ValueError(f"{self.node_name}: unknown parameter {name!r}")
            values[name] = value
        return self.validated(values)
