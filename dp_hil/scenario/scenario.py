"""Scenario files (config/scenarios/*.yaml): one DP case, mapped onto the nodes' parameters.

One function, `scenario_parameters`, turns a scenario file into per-node parameter values; the
node graph runs on exactly those values and the in-process loop builds its core configs from
them through the same contracts (`dp_*/params.py`), so the two cannot drift. Every default is
the contract's (which takes it from the core's config): a key the file leaves out is the
parameter's default.

Sections:
  rate_hz, duration_s                     plant timing
  vessel: {M, D, thrusters}              the true vessel the plant integrates (M, D full 3x3,
                                          3 diagonal or 9 row-major; thruster positions and
                                          physical limits)
  model: {M, D, thrusters}               what observer, controller and allocator believe;
                                          each key defaults to the vessel's
  initial: {x, y, psi_deg, nu}, setpoint: {x, y, psi_deg}
  observer: nonlinear | none, observer_thrust: applied | allocated | commanded,
  control_law: backstepping | pid
  sensors: ideal (default: the true eta, nu every sample) | {rate_hz, position_noise_m,
                                          heading_noise_deg, position_bias_m, heading_bias_deg,
                                          dropout_probability, velocity, velocity_noise}
  gains, fuzzy, reference_model, allocation, disturbance, environment (seed, scale), bias,
  current, wind, waves, estimator, pid: {key: value} -> the parameter
                                          `<section>.<key>` of whichever node has it
  plant / observer / controller / allocator (as mappings): parameters passed to that node
                                          as they are, e.g. `plant: {substeps: 8}`
Unknown keys are errors (a typo must not silently fall back to a default). Angles in the file
are degrees where the key says `_deg`; everything else is SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from dp_allocation.allocation import AllocationConfig, Feasibility, feasibility
from dp_allocation.layout import LAYOUT_METHODS, LayoutConfig, layout_feasibility
from dp_allocation.params import ALLOCATOR, AllocatorSettings
from dp_common.arrays import FloatArray
from dp_common.params import AS_AHEAD, NO_SECTORS, NodeContract, period_ns
from dp_common.similarity import reference_scale
from dp_common.thrusters import DEFAULT_ANGLE, LEGACY_AXES, Kind, symmetric
from dp_control.params import CONTROLLER, ControllerSettings
from dp_hil.scenario.vessels import THRUSTER_KEYS, VesselSpec, library, load_vessel
from dp_observer.params import OBSERVER, ObserverSettings
from dp_plant.params import PLANT, PlantSettings

CONTRACTS: dict[str, NodeContract[Any]] = {
    "plant": PLANT,
    "observer": OBSERVER,
    "controller": CONTROLLER,
    "allocator": ALLOCATOR,
}
OBSERVERS = {"nonlinear": True, "none": False}
# nodes whose rate_hz is the plant's (the observer's sensor schedule, the controller's gain check)
RATE_FOLLOWERS = ("observer", "controller", "allocator")
# sections whose keys are parameters `<section>.<key>` of the node(s) that have them
PREFIX_SECTIONS = (
    "gains",
    "fuzzy",
    "reference_model",
    "allocation",
    "disturbance",
    "environment",
    "bias",
    "current",
    "wind",
    "waves",
    "estimator",
    "pid",
    "plausible",
)
_TOP_LEVEL = (
    "name",
    "description",
    "rate_hz",
    "duration_s",
    "vessel",
    "model",
    "initial",
    "setpoint",
    "observer",
    "observer_thrust",
    "control_law",
    "sensors",
    "failures",
    *PREFIX_SECTIONS,
    *CONTRACTS,
)


class _Params:
    """Per-node parameter values being collected; each set once, coerced to its ROS type."""

    def __init__(self) -> None:
        self.values: dict[str, dict[str, Any]] = {node: {} for node in CONTRACTS}
        self._where: dict[tuple[str, str], str] = {}

    def put(self, node: str, name: str, value: Any, where: str) -> None:
        spec = CONTRACTS[node].spec(name)
        previous = self._where.get((node, name))
        if previous is not None:
            raise ValueError(f"{where}: sets {node} parameter {name} again (already by {previous})")
        self._where[(node, name)] = where
        self.values[node][name] = spec.coerce(value, where)


def _section(data: Mapping[str, Any], key: str, allowed: tuple[str, ...]) -> Mapping[str, Any]:
    section = data.get(key, {})
    if not isinstance(section, Mapping):
        raise ValueError(f"{key}: expected a mapping, got {section!r}")
    for k in section:
        if k not in allowed:
            raise ValueError(f"{key}.{k}: unknown key; allowed: {sorted(allowed)}")
    return section


def _thruster_arrays(items: Any, where: str) -> dict[str, list[Any]]:
    """Thruster items (a vessel file's keys, or CyberShip II's {name, x, y, axis}) as the
    nodes' per-thruster parameter arrays."""
    if not isinstance(items, list) or not items:
        raise ValueError(f"{where}: expected a non-empty list of {{name, type, x, y, ...}}")
    rows = [_thruster_row(item, f"{where}[{i}]") for i, item in enumerate(items)]
    return {f"thrusters.{k}": [r[k] for r in rows] for k in rows[0]}


def _thruster_row(item: Any, where: str) -> dict[str, Any]:
    if not isinstance(item, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {item!r}")
    unknown = set(item) - {*THRUSTER_KEYS, "axis"}
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}")
    missing = sorted({"name", "x", "y"} - set(item))
    if missing:
        raise ValueError(f"{where}: missing keys {missing}")
    kinds = [k for k in ("type", "axis") if k in item]
    if len(kinds) != 1:
        raise ValueError(f"{where}: give type (or CyberShip II's axis: surge / sway), once")
    kind = str(item[kinds[0]])
    legacy = LEGACY_AXES.get(kind)  # surge / sway: a fixed thruster at 0, a tunnel at 90 deg
    if legacy is not None:
        kind = str(legacy[0])
    line = DEFAULT_ANGLE[Kind(kind)] if kind in set(Kind) else 0.0
    low, high = item.get("angle_range_deg", [-math.inf, math.inf])
    sectors = item.get("forbidden_deg", [])
    if not isinstance(sectors, list):
        raise ValueError(f"{where}.forbidden_deg: expected a list of [from, to], got {sectors!r}")
    return {
        "names": item["name"],
        "x": item["x"],
        "y": item["y"],
        "axis": kind,
        "max_thrust_N": item.get("max_thrust_N", math.inf),
        "angle_deg": item.get("angle_deg", math.degrees(line)),
        "max_astern_N": item.get("max_astern_N", AS_AHEAD),
        "time_constant_s": item.get("time_constant_s", 0.0),
        "rate_limit_N_s": item.get("rate_limit_N_s", math.inf),
        "slew_deg_s": item.get("slew_deg_s", math.inf),
        "angle_min_deg": low,
        "angle_max_deg": high,
        "forbidden_deg": ", ".join(f"{a:g}..{b:g}" for a, b in sectors) or NO_SECTORS,
    }


DP_BANDWIDTH_RAD_S = 0.08  # full scale: a closed-loop position period of ~80 s, a DP vessel's


def bandwidth(spec: VesselSpec) -> float:
    """The position bandwidth [rad/s] at the vessel's scale: DP_BANDWIDTH_RAD_S Froude-scaled."""
    return DP_BANDWIDTH_RAD_S * math.sqrt(spec.scale)


PID_DAMPING_MARGIN = 1.02  # PID's omega at least this x d / (3 m) per DOF (kd >= 0, in rounding)


def pid_bandwidth(spec: VesselSpec) -> list[float]:
    """PID's omega per DOF: the vessel's bandwidth, raised in a DOF whose own damping is faster
    to PID_DAMPING_MARGIN x d / (3 m) (the triple-pole design's derivative gain 3 m omega - d
    would be negative below it; CSAD's sway and yaw, the OSV's yaw)."""
    omega = bandwidth(spec)
    m, d = np.diag(np.asarray(spec.model.M)), np.diag(np.asarray(spec.model.D))
    floor = PID_DAMPING_MARGIN * d / (3.0 * m)
    return [max(omega, float(f)) for f in floor]


def derived_gains(spec: VesselSpec) -> dict[str, Any]:
    """Gains from the vessel (explicit ones override): with omega its bandwidth, K1 = omega I
    (z1 decays at omega), K2 = 2 omega M (M z2_dot = -K2 z2 + d~: the inner loop twice as
    fast), K0 = 2 omega I (the disturbance estimate as fast); the paper's conditions checked on
    them Froude-scaled to its model (reference_scale: dp_common/similarity.py)."""
    omega = bandwidth(spec)
    length = spec.wind.get("length_m", spec.waves.get("length_m"))
    r = 1.0 if length is None else reference_scale(length / spec.scale)
    return {
        "K1": [omega] * 3,
        "K2": (2.0 * omega * spec.model.M).reshape(-1).tolist(),
        "K0": [2.0 * omega] * 3,
        "reference_scale": r,
    }


def _vessel_data(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """`vessel: NAME_OR_FILE` (the library, dp_hil/scenario/vessels.py) expanded into the
    vessel's M, D, thrusters, its wind and wave-drift coefficients, its scale, gains derived
    from it (derived_gains) and, for a layout with azimuths, the constrained allocation; the
    scenario's own keys win. `model: NAME_OR_FILE` likewise for
    M, D and thrusters."""
    out = dict(data)
    for key in ("vessel", "model"):
        named = data.get(key)
        if not isinstance(named, str | Path):
            continue
        spec = load_vessel(named)
        raw = yaml.safe_load(spec.path.read_text())
        out[key] = {"M": raw["M"], "D": raw["D"], "thrusters": raw["thrusters"]}
        if key == "vessel":
            extra = {
                "environment": {"scale": spec.scale},
                "wind": dict(spec.wind),
                "waves": dict(spec.waves),
                "gains": derived_gains(spec),
                "pid": {"omega": pid_bandwidth(spec)},
            }
            if any(t.rotates for t in spec.thrusters):  # B^-1 cannot turn an azimuth
                extra["allocation"] = {"method": "constrained"}
            out = merged(extra, out)
    return out


def _pose(section: Mapping[str, Any], where: str, default: list[float]) -> list[float]:
    def number(key: str, fallback: float) -> float:
        value = section.get(key, fallback)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{where}.{key}: expected a number, got {value!r}")
        return float(value)

    return [
        number("x", default[0]),
        number("y", default[1]),
        math.radians(number("psi_deg", math.degrees(default[2]))),
    ]


def _sensors(section: Any, p: _Params) -> None:
    """`sensors: ideal` (the truth, every sample) or a mapping of the sensors' keys."""
    if isinstance(section, str):
        if section != "ideal":
            raise ValueError(
                f"sensors must be 'ideal' or a mapping of sensor keys, got {section!r}"
            )
        return
    if not isinstance(section, Mapping):
        raise ValueError(f"sensors: expected 'ideal' or a mapping, got {section!r}")
    allowed = sorted(
        s.name.split(".", 1)[1]
        for s in PLANT.specs
        if s.name.startswith("sensors.") and s.name != "sensors.ideal"
    )
    for key in section:
        if key not in allowed:
            raise ValueError(f"sensors.{key}: unknown key; allowed: {allowed}")
    values = {"ideal": False, "velocity": False, **section}
    for key, value in values.items():
        for node in ("plant", "observer"):
            if any(s.name == f"sensors.{key}" for s in CONTRACTS[node].specs):
                p.put(node, f"sensors.{key}", value, f"sensors.{key}")


def scenario_parameters(data: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The one mapping of a scenario file onto the nodes' parameters.

    Returns, per node, the parameters the file sets (the rest keep the contract's defaults).
    Errors name the offending key.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"scenario must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in _TOP_LEVEL:
            raise ValueError(f"{key}: unknown key; allowed: {sorted(set(_TOP_LEVEL))}")
    data = _vessel_data(data)
    p = _Params()
    _timing(data, p)
    _sensors(data.get("sensors", "ideal"), p)
    _vessel_and_model(data, p)
    _initial_and_setpoint(data, p)
    _choices(data, p)
    _failures(data.get("failures"), p)
    _prefix_sections(data, p)
    _node_sections(data, p)
    _feedback(p)
    return p.values


def _timing(data: Mapping[str, Any], p: _Params) -> None:
    for key in ("rate_hz", "duration_s"):
        if key in data:
            p.put("plant", key, data[key], key)
    if "rate_hz" in data:  # the estimator's sensor schedule and the gains' check follow it
        for node in RATE_FOLLOWERS:
            p.put(node, "rate_hz", data["rate_hz"], "rate_hz")


def _vessel_and_model(data: Mapping[str, Any], p: _Params) -> None:
    """`vessel` is the truth the plant integrates; `model` (default: the vessel) what the
    observer, the controller and the allocator believe; allocation.thrust_limits_N overrides
    the allocator's limits."""
    vessel = _section(data, "vessel", ("M", "D", "thrusters"))
    model = _section(data, "model", ("M", "D", "thrusters"))
    for matrix in ("M", "D"):
        if matrix in vessel:
            p.put("plant", f"vessel.{matrix}", vessel[matrix], f"vessel.{matrix}")
        believed = model.get(matrix, vessel.get(matrix))
        if believed is not None:
            where = f"model.{matrix}" if matrix in model else f"vessel.{matrix} (model default)"
            for node in ("observer", "controller"):
                p.put(node, f"vessel.{matrix}", believed, where)
    physical = (
        _thruster_arrays(vessel["thrusters"], "vessel.thrusters") if "thrusters" in vessel else {}
    )
    for name, values in physical.items():
        p.put("plant", name, values, "vessel.thrusters")
    modelled = (
        _thruster_arrays(model["thrusters"], "model.thrusters")
        if "thrusters" in model
        else physical
    )
    allocation = _section(data, "allocation", ("method", "weights", "thrust_limits_N"))
    source = "model.thrusters" if "thrusters" in model else "vessel.thrusters"
    for name, values in modelled.items():
        if name != "thrusters.max_thrust_N" or "thrust_limits_N" not in allocation:
            p.put("allocator", name, values, source)
    if "thrust_limits_N" in allocation:
        p.put(
            "allocator",
            "thrusters.max_thrust_N",
            allocation["thrust_limits_N"],
            "allocation.thrust_limits_N",
        )


def _initial_and_setpoint(data: Mapping[str, Any], p: _Params) -> None:
    initial = _section(data, "initial", ("x", "y", "psi_deg", "nu"))
    if initial:
        p.put(
            "plant",
            "initial.eta",
            _pose(initial, "initial", list(PLANT.defaults()["initial.eta"])),
            "initial",
        )
        if "nu" in initial:
            p.put("plant", "initial.nu", initial["nu"], "initial.nu")
    setpoint = _section(data, "setpoint", ("x", "y", "psi_deg"))
    if setpoint:
        missing = [k for k in ("x", "y", "psi_deg") if k not in setpoint]
        if missing:
            raise ValueError(f"setpoint: missing keys {missing} (a setpoint is x, y and psi_deg)")
        p.put(
            "controller",
            "initial_setpoint",
            _pose(setpoint, "setpoint", [0.0, 0.0, 0.0]),
            "setpoint",
        )


def _choices(data: Mapping[str, Any], p: _Params) -> None:
    """The observer (or none), its thrust input, the control law."""
    if "observer" in data and not isinstance(data["observer"], Mapping):
        kind = str(data["observer"])
        if kind not in OBSERVERS:
            raise ValueError(f"observer must be one of {list(OBSERVERS)}, got {kind!r}")
        p.put("observer", "enabled", OBSERVERS[kind], "observer")
    if "observer_thrust" in data:
        p.put("observer", "thrust_source", data["observer_thrust"], "observer_thrust")
        p.put(
            "allocator",
            "publish_allocated",
            data["observer_thrust"] == "allocated",
            "observer_thrust",
        )
    if "control_law" in data:
        p.put("controller", "law", data["control_law"], "control_law")


def _failures(items: Any, p: _Params) -> None:
    """`failures: [{at_s: 20, thrusters: [bow]}, ...]`: thrusters lost during the run (a group
    of several: what one fault takes out)."""
    if items is None:
        return
    if not isinstance(items, list):
        raise ValueError(f"failures: expected a list of {{at_s, thrusters}}, got {items!r}")
    entries = []
    for i, item in enumerate(items):
        where = f"failures[{i}]"
        if not isinstance(item, Mapping) or set(item) != {"at_s", "thrusters"}:
            raise ValueError(f"{where}: expected {{at_s, thrusters: [NAME, ...]}}, got {item!r}")
        at, names = item["at_s"], item["thrusters"]
        if isinstance(at, bool) or not isinstance(at, int | float):
            raise ValueError(f"{where}.at_s: expected a number, got {at!r}")
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise ValueError(f"{where}.thrusters: expected a list of thruster names, got {names!r}")
        entries.append(f"{float(at)!r}:{'+'.join(names)}")
    p.put("plant", "failures", entries or ["none"], "failures")


def _feedback(p: _Params) -> None:
    """A layout's allocation (pinv, constrained) starts from the thrusters' feedback: the plant
    publishes it and the allocator reads it (unless the file says otherwise)."""
    if p.values["allocator"].get("allocation.method") not in LAYOUT_METHODS:
        return
    for node in ("plant", "allocator"):
        if "thrust_feedback" not in p.values[node]:
            p.put(node, "thrust_feedback", True, "allocation.method")


def _prefix_sections(data: Mapping[str, Any], p: _Params) -> None:
    """A section whose keys are parameters `<section>.<key>` of every node that has them."""
    for section in PREFIX_SECTIONS:
        for key, value in _section(data, section, tuple(data.get(section) or ())).items():
            name = f"{section}.{key}"
            if name == "allocation.thrust_limits_N":
                continue
            nodes = [n for n, c in CONTRACTS.items() if any(s.name == name for s in c.specs)]
            if not nodes:
                known = sorted(
                    s.name.split(".", 1)[1]
                    for c in CONTRACTS.values()
                    for s in c.specs
                    if s.name.startswith(section + ".")
                )
                raise ValueError(f"{name}: unknown key; allowed: {known}")
            for node in nodes:
                p.put(node, name, value, name)


def _node_sections(data: Mapping[str, Any], p: _Params) -> None:
    """A section named after a node: that node's parameters by their ROS names."""
    for node, contract in CONTRACTS.items():
        passed = data.get(node)
        if isinstance(passed, Mapping):
            for name, value in passed.items():
                if not any(s.name == name for s in contract.specs):
                    raise ValueError(
                        f"{node}.{name}: unknown {node} parameter; "
                        f"allowed: {sorted(s.name for s in contract.specs)}"
                    )
                p.put(node, str(name), value, f"{node}.{name}")


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated DP case: every node's parameter values and the settings they build."""

    name: str
    params: dict[str, dict[str, Any]]  # complete per-node values (defaults filled in)
    plant: PlantSettings
    observer: ObserverSettings
    controller: ControllerSettings
    allocator: AllocatorSettings
    description: str = ""

    @property
    def rate_hz(self) -> float:
        return self.plant.rate_hz

    @property
    def duration_s(self) -> float:
        return self.plant.duration_s

    @property
    def dt(self) -> float:
        return period_ns(self.rate_hz) * 1e-9

    @property
    def steps(self) -> int:
        return round(self.duration_s * self.rate_hz)

    @property
    def eta0(self) -> FloatArray:
        return self.plant.eta0

    @property
    def nu0(self) -> FloatArray:
        return self.plant.nu0

    @property
    def eta_d(self) -> FloatArray:
        """The setpoint; without one the controller holds the first pose (the initial one)."""
        sp = self.controller.initial_setpoint
        return self.plant.eta0 if sp is None else sp

    @property
    def observer_thrust(self) -> str:
        return self.observer.thrust_source

    def feasibility(self) -> list[tuple[str, AllocationConfig | LayoutConfig, Feasibility]]:
        """Can the thrusters hold the steady disturbance, B u = -d, within the allocator's
        limits and within the physical ones the plant enforces (they may differ)? A layout with
        azimuths or other limits astern: its static balance (dp_allocation.layout.hold)."""
        thrusters = self.plant.config.thrusters
        physical: AllocationConfig | LayoutConfig = (
            AllocationConfig(thrusters)
            if symmetric(thrusters) and not any(t.rotates for t in thrusters)
            else LayoutConfig(thrusters)
        )
        steady = self.plant.config.environment.steady(self.plant.config.model.D)

        def check(cfg: AllocationConfig | LayoutConfig) -> Feasibility:
            if isinstance(cfg, LayoutConfig):
                return layout_feasibility(cfg, -steady)
            return feasibility(cfg, -steady)

        return [
            (label, cfg, check(cfg))
            for label, cfg in (
                ("allocation limits", self.allocator.config),
                ("physical limits", physical),
            )
        ]

    def graph_parameters(
        self, mode: str, overrides: Mapping[str, Mapping[str, Any]] | None = None
    ) -> dict[str, dict[str, Any]]:
        """Every node's parameters for running this case through the graph in `mode`."""
        params = {node: dict(values) for node, values in self.params.items()}
        params["plant"]["mode"] = PLANT.spec("mode").coerce(mode, "mode")
        for node, values in (overrides or {}).items():
            params[node].update(values)
        return params

    def changed_parameters(self, mode: str) -> dict[str, dict[str, Any]]:
        """graph_parameters(mode) without the values that equal the contract's default: what
        a params file must say (a node declares its defaults itself)."""
        changed = {}
        for node, values in self.graph_parameters(mode).items():
            defaults = CONTRACTS[node].defaults()
            changed[node] = {k: v for k, v in values.items() if not _equal(v, defaults[k])}
        return changed

    def with_params(self, overrides: Mapping[str, Mapping[str, Any]]) -> Scenario:
        """The same case with some node parameters changed (validated like the file's)."""
        params = {
            node: {**values, **overrides.get(node, {})} for node, values in self.params.items()
        }
        return scenario_from_params(self.name, params, self.description)

    def with_timing(
        self, duration_s: float | None = None, rate_hz: float | None = None
    ) -> Scenario:
        timing = {
            k: v for k, v in (("duration_s", duration_s), ("rate_hz", rate_hz)) if v is not None
        }
        # the estimator counts its sensor schedule in plant samples, the controller's gains are
        # checked at the rate: both follow it
        follow = {} if rate_hz is None else {"rate_hz": rate_hz}
        return self.with_params({"plant": timing, **dict.fromkeys(RATE_FOLLOWERS, follow)})


def _equal(a: Any, b: Any) -> bool:
    """Parameter values equal, NaN equal to NaN (an unset setpoint)."""
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b) and type(a) is type(b)


def scenario_from_params(
    name: str, params: Mapping[str, Mapping[str, Any]], description: str = ""
) -> Scenario:
    """Build every node's settings from (partial) parameter values, as the nodes do."""
    unknown = set(params) - set(CONTRACTS)
    if unknown:
        raise ValueError(f"parameters for unknown nodes {sorted(unknown)}")
    values = {node: c.values(params.get(node)) for node, c in CONTRACTS.items()}
    for node in RATE_FOLLOWERS:  # first: the gains are judged at the controller's rate
        if values[node]["rate_hz"] != values["plant"]["rate_hz"]:
            raise ValueError(
                f"rate_hz: the plant runs at {values['plant']['rate_hz']:g} Hz but the {node} "
                f"is set for {values[node]['rate_hz']:g} Hz; set rate_hz at the top level (it "
                f"goes to the plant and to {' and '.join(RATE_FOLLOWERS)})"
            )
    settings = {node: c.validated(values[node]) for node, c in CONTRACTS.items()}
    if not settings["plant"].duration_s > 0.0:
        raise ValueError("duration_s: a scenario needs a run length > 0 [s]")
    for node, contract in CONTRACTS.items():
        for spec in contract.specs:
            if spec.runtime_only and values[node][spec.name] != spec.default:
                raise ValueError(
                    f"{spec.name}: set on a running graph only (`ros2 param set "
                    f"/cs2/{node} {spec.name} ...`), not by a scenario (the in-process loop "
                    "has nothing it could act on)"
                )
    return Scenario(name=name, params=values, description=description, **settings)


def scenario_from_dict(data: Mapping[str, Any], name: str = "scenario") -> Scenario:
    """Build and validate a Scenario; errors name the offending key."""
    params = scenario_parameters(data)
    return scenario_from_params(
        str(data.get("name", name)), params, str(data.get("description", ""))
    )


def read_yaml_mapping(path: str | Path, what: str) -> dict[str, Any]:
    """A YAML file that holds a mapping (empty: {}); errors are one line naming the file and,
    for a syntax error, the line and the problem."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ValueError(f"{p}: cannot read {what}: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or type(exc).__name__
        where = f"line {mark.line + 1}: " if mark is not None else ""
        raise ValueError(f"{p}: not valid YAML ({where}{problem})") from exc
    if data is not None and not isinstance(data, dict):
        raise ValueError(f"{p}: {what} must be a mapping, got {type(data).__name__}")
    return data or {}


def read_scenario_data(path: str | Path) -> dict[str, Any]:
    """The scenario file as a dict (for variants built by overriding keys)."""
    data = read_yaml_mapping(path, "scenario")
    if not data:
        raise ValueError(
            f"{path}: the scenario file is empty; a scenario names at least its run "
            "(e.g. copy config/scenarios/paper.yaml)"
        )
    return data


def merged(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """data with overrides applied key by key (nested mappings merged, not replaced)."""
    out = dict(data)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merged(out[key], value)
        else:
            out[key] = value
    return out


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario YAML file; a bad file is a ValueError naming the file and the key."""
    p = Path(path)
    data = scenario_file_data(p)
    try:
        return scenario_from_dict(data, name=p.stem)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from exc


def scenario_file_data(path: Path) -> dict[str, Any]:
    """A scenario file's data with a vessel (or model) file it names found next to it."""
    data = read_scenario_data(path)
    for key in ("vessel", "model"):
        named = data.get(key)
        if isinstance(named, str) and named not in library() and not Path(named).is_absolute():
            data = {**data, key: str(path.parent / named)}
    return data


def vessel_or_scenario_data(name: str | Path) -> tuple[dict[str, Any], str]:
    """The scenario data and name of a scenario file, or of a vessel (of the library, or a
    vessel file: it has `thrusters` and `source` and no scenario keys) as a scenario holding
    only it; ValueError naming what it is not."""
    p = Path(name)
    if not p.exists():
        if str(name) in library():
            return {"vessel": str(name), "duration_s": 1.0}, str(name)
        raise ValueError(
            f"{name}: neither a scenario file nor a vessel of the library {sorted(library())}"
        )
    data = yaml.safe_load(p.read_text())
    if isinstance(data, Mapping) and "thrusters" in data and "source" in data:
        return {"vessel": str(p), "duration_s": 1.0}, p.stem
    return scenario_file_data(p), p.stem


def vessel_or_scenario(name: str | Path) -> Scenario:
    """vessel_or_scenario_data's scenario."""
    data, label = vessel_or_scenario_data(name)
    try:
        return scenario_from_dict(data, name=label)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from exc
