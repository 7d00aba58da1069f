"""ROS-free parameter contracts: name, default, description, range, whether tunable live.

Each subsystem declares its node's contract next to its core (`dp_plant/params.py`, ...): the
parameters and the one builder that turns their values into the core's validated config. The
rclpy side (`dp_hil.ros.param_bridge`) declares them on a node and routes every change through
that builder; the scenario files and the in-process loop go through the same builders, so the
graph and the loop cannot drift. Defaults come from the core's config dataclass (`default_of`),
so each default exists once, next to what it configures.

Values are ROS parameter types: bool, int, float, str, and flat lists of float or str
(matrices: 3 diagonal or 9 row-major entries).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import MISSING, dataclass, fields
from typing import Any, Generic, TypeVar

import numpy as np

from dp_common.choices import Executor, StrangerAction, values
from dp_common.thrusters import CS2_THRUSTERS, LEGACY_AXES, Thruster
from dp_common.vessel import VesselModel

CS2_AXES = ("fixed", "fixed", "tunnel")  # CyberShip II's thrusters (angle_deg 0, 0, 90)

ParamValue = bool | int | float | str | list[float] | list[str]
T = TypeVar("T")


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter. read_only: fixed after start (vessel geometry); else tunable live.

    choices: the allowed values of a string parameter (also shown in its description).
    runtime_only: set on a running node only (`ros2 param set`, fault injection), never by a
    scenario: the in-process loop has nothing it could act on.
    """

    name: str
    default: ParamValue
    description: str
    read_only: bool = True
    min_value: float | None = None
    max_value: float | None = None
    choices: tuple[str, ...] | None = None
    runtime_only: bool = False

    def coerce(self, value: Any, where: str | None = None) -> ParamValue:
        """value as this parameter's ROS type; a wrong type is an error naming `where`."""
        name = where or self.name
        d = self.default
        if isinstance(d, bool):
            if not isinstance(value, bool):
                raise ValueError(f"{name}: expected true or false, got {value!r}")
            return value
        if isinstance(d, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{name}: expected an integer, got {value!r}")
            return value
        if isinstance(d, float):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name}: expected a number, got {value!r}")
            return float(value)
        if isinstance(d, str):
            if not isinstance(value, str):
                raise ValueError(f"{name}: expected a string, got {value!r}")
            if self.choices is not None and value not in self.choices:
                raise ValueError(f"{name} must be one of {list(self.choices)}, got {value!r}")
            return value
        if d and isinstance(d[0], str):
            if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
                raise ValueError(f"{name}: expected a list of strings, got {value!r}")
            return [str(v) for v in value]
        try:
            flat = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}: expected numbers, got {value!r}") from exc
        if any(isinstance(v, bool) for v in np.asarray(value, dtype=object).reshape(-1)):
            raise ValueError(f"{name}: expected numbers, got {value!r}")
        return [float(v) for v in flat]


@dataclass(frozen=True)
class NodeContract(Generic[T]):
    """A node's parameters and the function that turns their values into validated settings."""

    node_name: str
    specs: tuple[ParamSpec, ...]
    build: Callable[[Mapping[str, Any]], T]

    def spec(self, name: str) -> ParamSpec:
        for s in self.specs:
            if s.name == name:
                return s
        raise ValueError(f"{self.node_name}: unknown parameter {name!r}")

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
        for spec in self.specs:
            value = values.get(spec.name)
            if spec.choices is not None and value not in spec.choices:
                raise ValueError(
                    f"{self.node_name}: parameter {spec.name} must be one of "
                    f"{list(spec.choices)}, got {value!r}"
                )
        try:
            settings = self.build(values)
        except (ValueError, TypeError) as exc:
            names = self.culprits(values)
            prefix = f"parameter {', '.join(names)}: " if names else ""
            raise ValueError(f"{self.node_name}: {prefix}{exc}") from exc
        for spec in self.specs:  # the range a node's parameter descriptor enforces, so that
            value = values.get(spec.name)  # simulate, run and a single node agree
            lo = -math.inf if spec.min_value is None else spec.min_value
            hi = math.inf if spec.max_value is None else spec.max_value
            numeric = isinstance(value, int | float) and not isinstance(value, bool)
            if numeric and not lo <= value <= hi:  # type: ignore[operator]
                raise ValueError(
                    f"{self.node_name}: parameter {spec.name} must be in [{lo:g}, {hi:g}], "
                    f"got {value!r}"
                )
        return settings

    def values(self, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Every parameter's value: the defaults updated with overrides, each of its ROS type."""
        values = self.defaults()
        for name, value in (overrides or {}).items():
            values[name] = self.spec(name).coerce(value)
        return values

    def settings(self, overrides: Mapping[str, Any] | None = None) -> T:
        """Settings from the defaults updated with overrides (unknown names are an error)."""
        return self.validated(self.values(overrides))


def default_of(cls: type, name: str) -> Any:
    """The default of field `name` of the (config) dataclass `cls`, from its default factory."""
    for f in fields(cls):
        if f.name == name:
            if f.default is not MISSING:
                return f.default
            if f.default_factory is not MISSING:
                return f.default_factory()
            break
    raise ValueError(f"{cls.__name__}.{name} has no default")


def flat(value: Any) -> list[float]:
    """A matrix or vector as the flat double array a ROS parameter holds."""
    return [float(v) for v in np.asarray(value, dtype=float).reshape(-1)]


def diagonal(value: Any) -> list[float]:
    """The diagonal of a matrix default (what a 3-entry matrix parameter means)."""
    return flat(np.diag(np.asarray(value, dtype=float)))


# --- specs shared by several contracts: the vessel model and the thruster set ---------------
_DEFAULT_MODEL = VesselModel()


def vessel_specs(meaning: str) -> tuple[ParamSpec, ...]:
    return (
        ParamSpec(
            "vessel.M",
            diagonal(_DEFAULT_MODEL.M),
            f"{meaning} inertia M incl. added mass: 3 diagonal or 9 row-major",
        ),
        ParamSpec("vessel.D", diagonal(_DEFAULT_MODEL.D), f"{meaning} damping D: 3 diagonal or 9"),
    )


def vessel_model(v: Mapping[str, Any]) -> VesselModel:
    return VesselModel(np.asarray(v["vessel.M"], float), np.asarray(v["vessel.D"], float))


# a thruster's astern limit as the parameter says "the same as ahead"
AS_AHEAD = -1.0
NO_SECTORS = "none"  # a thruster without forbidden sectors (rcl's YAML and '' do not mix well)
# the thruster parameters beyond name, position, kind and limit, with their defaults per thruster
_THRUSTER_EXTRAS: dict[str, tuple[float | str, str]] = {
    "angle_deg": (0.0, "line of a fixed or tunnel thruster, start of an azimuth [deg from "
                  "forward towards starboard]; a tunnel's default 90"),
    "max_astern_N": (AS_AHEAD, "astern limit [N] (0: ahead only; -1: the same as ahead)"),
    "time_constant_s": (0.0, "first-order response of the delivered thrust [s] (0: at once)"),
    "rate_limit_N_s": (math.inf, "largest rate of change of the delivered thrust [N/s]"),
    "slew_deg_s": (math.inf, "azimuth: slew rate [deg/s] (inf: turns at once)"),
    "angle_min_deg": (-math.inf, "azimuth: smallest angle [deg] (-inf with max inf: free)"),
    "angle_max_deg": (math.inf, "azimuth: largest angle [deg]"),
    "forbidden_deg": (NO_SECTORS, "azimuth: forbidden sectors 'from..to' [deg], comma-"
                      "separated (clockwise from `from`), or 'none'"),
}  # fmt: skip


def thruster_specs(limit_meaning: str) -> tuple[ParamSpec, ...]:
    """One array per property, an entry per thruster (thrusters.names' order)."""
    return (
        ParamSpec("thrusters.names", [t.name for t in CS2_THRUSTERS], "thruster names, in order"),
        ParamSpec("thrusters.x", [t.x for t in CS2_THRUSTERS], "x of each thruster from CG [m]"),
        ParamSpec("thrusters.y", [t.y for t in CS2_THRUSTERS], "y (starboard) from CG [m]"),
        ParamSpec(
            "thrusters.axis",
            list(CS2_AXES),
            "kind per thruster: fixed, tunnel or azimuth (surge / sway: a fixed one at 0 deg / "
            "a tunnel at 90 deg, CyberShip II's)",
        ),
        ParamSpec(
            "thrusters.max_thrust_N",
            [t.max_thrust_N for t in CS2_THRUSTERS],
            f"ahead limit [N] (|T| when the same astern): {limit_meaning}",
        ),
        *(
            ParamSpec(f"thrusters.{key}", _per_thruster(key, default), doc)
            for key, (default, doc) in _THRUSTER_EXTRAS.items()
        ),
    )


def _per_thruster(key: str, default: float | str) -> ParamValue:
    """CyberShip II's value of a thruster property, one per thruster."""
    if key == "angle_deg":
        return [math.degrees(t.line) for t in CS2_THRUSTERS]
    if isinstance(default, str):
        return [default] * len(CS2_THRUSTERS)
    return [float(default)] * len(CS2_THRUSTERS)


def _sectors(text: str, where: str) -> tuple[tuple[float, float], ...]:
    """'150..210, 300..320' [deg] -> ((from, to), ...) [rad]."""
    sectors: list[tuple[float, float]] = []
    if text.strip() == NO_SECTORS:
        return ()
    for part in (p.strip() for p in text.split(",") if p.strip()):
        ends = part.split("..")
        try:
            low, high = (math.radians(float(e)) for e in ends)
        except ValueError as exc:
            raise ValueError(f"{where}: expected 'from..to' in degrees, got {part!r}") from exc
        sectors.append((low, high))
    return tuple(sectors)


def thrusters_from(v: Mapping[str, Any]) -> tuple[Thruster, ...]:
    names = list(v["thrusters.names"])
    keys = ("x", "y", "axis", "max_thrust_N", *_THRUSTER_EXTRAS)
    arrays = {k: list(v[f"thrusters.{k}"]) for k in keys}
    for key, entries in arrays.items():
        if len(entries) != len(names):
            raise ValueError(
                f"thrusters.{key}: expected {len(names)} entries (one per thrusters.names), "
                f"got {len(entries)}"
            )
    return tuple(
        _thruster(str(name), {k: arrays[k][i] for k in keys}) for i, name in enumerate(names)
    )


def _thruster(name: str, e: Mapping[str, Any]) -> Thruster:
    kind = str(e["axis"])
    rotates = kind == "azimuth"
    if kind in LEGACY_AXES and not math.isclose(
        math.radians(float(e["angle_deg"])), LEGACY_AXES[kind][1], abs_tol=1e-12
    ):
        raise ValueError(
            f"thruster {name!r}: {kind} is a thruster at {math.degrees(LEGACY_AXES[kind][1]):g} "
            f"deg, not {e['angle_deg']!r} (thrusters.angle_deg): say fixed or tunnel"
        )
    low, high = float(e["angle_min_deg"]), float(e["angle_max_deg"])
    if math.isinf(low) != math.isinf(high):
        raise ValueError(
            f"thruster {name!r}: thrusters.angle_min_deg and angle_max_deg are both finite "
            f"(a range) or both infinite (free), got {low!r}, {high!r}"
        )
    angle_range = None if low == -math.inf and high == math.inf else (
        math.radians(low), math.radians(high))  # fmt: skip
    astern = float(e["max_astern_N"])
    slew = float(e["slew_deg_s"])
    return Thruster(
        name,
        float(e["x"]),
        float(e["y"]),
        kind,
        float(e["max_thrust_N"]),
        math.radians(float(e["angle_deg"])) if kind not in ("surge", "sway") else None,
        None if astern == AS_AHEAD else astern,
        angle_range,
        math.radians(slew) if rotates or slew != math.inf else math.inf,
        _sectors(str(e["forbidden_deg"]), f"thrusters.forbidden_deg ({name})"),
        float(e["time_constant_s"]),
        float(e["rate_limit_N_s"]),
    )


def period_ns(rate_hz: float) -> int:
    """Sample period in integer nanoseconds; stamps are k * period_ns, so they never drift."""
    return round(1e9 / rate_hz)


def finite_non_negative(name: str, value: Any) -> float:
    x = float(value)
    if not (math.isfinite(x) and x >= 0.0):
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return x


# The observer's and the controller's: how the paper's conditions on their gains are scaled.
REFERENCE_SCALE_SPEC = ParamSpec(
    "gains.reference_scale",
    1.0,
    "the vessel's length over CyberShip II's (1.255 m): the paper's conditions on the gains are "
    "checked Froude-scaled to its model (dp_common/similarity.py); 1: the paper's vessel; a "
    "vessel of the library sets it",
    True,
    1e-3,
    1e4,
)
# Every node rejects input messages stamped further than this from its clock (dp_hil.ros.checks).
WINDOW_SPEC = ParamSpec(
    "input_stamp_window_s",
    2.0,
    "inputs stamped more than this [s] before or after the node's clock (sim time in lockstep) "
    "are rejected as stale or from the future; 0 = no check (e.g. to feed recorded messages)",
    True,
    0.0,
    86400.0,
)

# A node process whose arguments or parameters are refused exits with this code (the launcher
# never respawns it: a new process would refuse them again).
EXIT_BAD_PARAMETER = 2
# the rclpy executors a node process may spin (dp_hil.ros.process.make_executor); first: default
EXECUTORS = values(Executor)
# One source per chain topic: a publisher on a node's input other than the one the topic table
# names (this namespace's plant, observer, controller or allocator) is a stranger.
STRANGER_SPEC = ParamSpec(
    "stranger_action",
    StrangerAction.SAFE.value,
    "a publisher on one of the node's chain inputs other than the node the topic table names "
    "(a stranger on the domain, a second endpoint): safe (ignore that input while it is there; "
    "the plant's watchdog then applies its safe action) or report (ERROR only)",
    choices=values(StrangerAction),
)


@dataclass(frozen=True, kw_only=True)
class ChainInputs:
    """What every node's settings say about its inputs (dp_hil.ros.node reads them): the stamp
    window [s] (0: no check) and what a stranger on a chain input makes it do."""

    input_stamp_window_s: float = 2.0
    stranger_action: StrangerAction = StrangerAction.SAFE


def chain_inputs(v: Mapping[str, Any]) -> dict[str, Any]:
    """ChainInputs' fields from a contract's values (its WINDOW_SPEC and STRANGER_SPEC)."""
    return {
        "input_stamp_window_s": float(v["input_stamp_window_s"]),
        "stranger_action": StrangerAction(v["stranger_action"]),
    }


# A control-side node restarts its adaptive and estimator states after a gap in its inputs.
GAP_SPEC = ParamSpec(
    "max_gap_periods",
    10,
    "inputs further apart than this many sample periods are a gap: the node reports it and "
    "restarts its adaptive/estimator state (no integration over the gap)",
    True,
    2,
    1_000_000,
)

# What the plant (sensors) and the control side (estimator) both know of the sensors.
SENSOR_SPECS = (
    ParamSpec(
        "sensors.ideal",
        True,
        "true: the control side gets the true eta and nu every sample (the paper); false: "
        "measurements with noise, bias, a lower rate and dropouts (sensors.*)",
    ),
    ParamSpec(
        "sensors.rate_hz",
        0.0,
        "position/heading sensor rate [Hz], must divide rate_hz; 0 = every sample",
        True,
        0.0,
        1000.0,
    ),
    ParamSpec(
        "sensors.velocity",
        True,
        "a velocity sensor (DVL-like u, v; gyro r); ideal sensors always have one",
    ),
)
