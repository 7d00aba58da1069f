"""Scenario files (config/scenarios/*.yaml): one DP case, turned into the four core configs.

Unknown keys are errors (a typo must not silently fall back to a default). Angles in the file
are degrees where the key says `_deg`; everything else is SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from dp_allocation.allocation import AllocationConfig, Feasibility, feasibility
from dp_common.arrays import FloatArray
from dp_common.thrusters import CS2_THRUSTERS, Thruster
from dp_common.validation import one_of, positive, vector
from dp_common.vessel import CS2_D_DIAG, CS2_M_DIAG, VesselModel
from dp_control.backstepping import BacksteppingConfig
from dp_control.controller import ControllerConfig
from dp_control.fuzzy import FuzzyConfig
from dp_control.reference_model import ReferenceModelConfig
from dp_hil.ros.topics import THRUST_SOURCE_TOPICS
from dp_observer.observer import ObserverConfig
from dp_plant.plant import PlantConfig

OBSERVERS = ("nonlinear", "none")

_SCHEMA: dict[str, Any] = {
    "name": None,
    "description": None,
    "rate_hz": None,
    "duration_s": None,
    "vessel": {"M": None, "D": None},
    "plant": {"M": None, "D": None, "substeps": None},
    "thrusters": None,
    "allocation": {"method": None, "thrust_limits_N": None, "weights": None},
    "initial": {"x": None, "y": None, "psi_deg": None, "nu": None},
    "setpoint": {"x": None, "y": None, "psi_deg": None},
    "disturbance": {"d": None},
    "gains": {"K0": None, "K1": None, "K2": None},
    "observer": None,
    "observer_thrust": None,
    "fuzzy": {
        k: None
        for k in ("enabled", "gamma_omega", "K3", "gamma_eps", "K4", "centers", "width", "scale")
    },
    "reference_model": {k: None for k in ("enabled", "omega", "zeta", "v_max", "a_max")},
}
THRUST_SOURCES = tuple(THRUST_SOURCE_TOPICS)
_THRUSTER_KEYS = {"name", "x", "y", "axis", "max_thrust_N"}


def _check_keys(data: Mapping[str, Any], schema: Mapping[str, Any], where: str) -> None:
    for key, value in data.items():
        if key not in schema:
            raise ValueError(f"{where}{key}: unknown key; allowed: {sorted(schema)}")
        sub = schema[key]
        if sub is not None:
            if not isinstance(value, Mapping):
                raise ValueError(f"{where}{key}: expected a mapping, got {value!r}")
            _check_keys(value, sub, f"{where}{key}.")


def period_ns(rate_hz: float) -> int:
    """Sample period in integer nanoseconds; stamps are k * period_ns, so they never drift."""
    return round(1e9 / rate_hz)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated DP case: timing, initial state, setpoint and the configs of the four cores."""

    name: str
    rate_hz: float
    duration_s: float
    eta0: FloatArray
    nu0: FloatArray
    eta_d: FloatArray
    plant: PlantConfig
    observer: ObserverConfig | None  # None: `observer: none`, the controller gets d_hat = 0
    controller: BacksteppingConfig
    allocation: AllocationConfig
    description: str = ""
    observer_thrust: str = "applied"  # eq (24) applied B tau_p | allocated B u | eq (8) commanded
    fuzzy: FuzzyConfig | None = None
    reference: ReferenceModelConfig | None = None

    @property
    def controller_config(self) -> ControllerConfig:
        return ControllerConfig(self.controller, self.fuzzy, self.reference)

    def feasibility(self) -> list[tuple[str, AllocationConfig, Feasibility]]:
        """Can the thrusters hold the steady disturbance, B u = -d, within the allocator's
        limits and within the physical ones the plant enforces (they may differ)?"""
        physical = AllocationConfig(self.plant.thrusters)
        return [
            (label, cfg, feasibility(cfg, -self.plant.d))
            for label, cfg in (
                ("allocation limits", self.allocation),
                ("physical limits", physical),
            )
        ]

    @property
    def dt(self) -> float:
        return period_ns(self.rate_hz) * 1e-9

    @property
    def steps(self) -> int:
        return round(self.duration_s * self.rate_hz)

    def with_timing(
        self, duration_s: float | None = None, rate_hz: float | None = None
    ) -> Scenario:
        return replace(
            self,
            duration_s=self.duration_s
            if duration_s is None
            else positive("duration_s", duration_s),
            rate_hz=self.rate_hz if rate_hz is None else positive("rate_hz", rate_hz),
        )


def _thrusters(
    items: Any, allocation_limits: Any
) -> tuple[tuple[Thruster, ...], tuple[Thruster, ...]]:
    """(physical thrusters for the plant, the same geometry with the allocator's limits)."""
    if items is None:
        physical = CS2_THRUSTERS
    else:
        if not isinstance(items, list) or not items:
            raise ValueError("thrusters: expected a non-empty list of {name, x, y, axis}")
        physical_list = []
        for i, item in enumerate(items):
            if not isinstance(item, Mapping):
                raise ValueError(f"thrusters[{i}]: expected a mapping, got {item!r}")
            unknown = set(item) - _THRUSTER_KEYS
            if unknown:
                raise ValueError(f"thrusters[{i}]: unknown keys {sorted(unknown)}")
            missing = {"name", "x", "y", "axis"} - set(item)
            if missing:
                raise ValueError(f"thrusters[{i}]: missing keys {sorted(missing)}")
            physical_list.append(
                Thruster(
                    str(item["name"]),
                    float(item["x"]),
                    float(item["y"]),
                    str(item["axis"]),
                    float(item.get("max_thrust_N", math.inf)),
                )
            )
        physical = tuple(physical_list)
    if allocation_limits is None:
        return physical, physical
    limits = vector("allocation.thrust_limits_N", allocation_limits, len(physical), finite=False)
    return physical, tuple(
        replace(t, max_thrust_N=float(lim)) for t, lim in zip(physical, limits, strict=True)
    )


def _pose(
    section: Mapping[str, Any], where: str, default: tuple[float, float, float]
) -> FloatArray:
    x = float(section.get("x", default[0]))
    y = float(section.get("y", default[1]))
    psi = math.radians(float(section.get("psi_deg", math.degrees(default[2]))))
    return vector(where, [x, y, psi], 3)


def scenario_from_dict(data: Mapping[str, Any], name: str = "scenario") -> Scenario:
    """Build and validate a Scenario; errors name the offending key."""
    if not isinstance(data, Mapping):
        raise ValueError(f"scenario must be a mapping, got {type(data).__name__}")
    _check_keys(data, _SCHEMA, "")
    vessel = data.get("vessel", {})
    nominal = VesselModel(
        np.asarray(vessel.get("M", CS2_M_DIAG), float),
        np.asarray(vessel.get("D", CS2_D_DIAG), float),
    )
    plant_section = data.get("plant", {})
    true_model = VesselModel(
        np.asarray(plant_section.get("M", nominal.M), float),
        np.asarray(plant_section.get("D", nominal.D), float),
    )
    allocation_section = data.get("allocation", {})
    physical, allocated = _thrusters(
        data.get("thrusters"), allocation_section.get("thrust_limits_N")
    )
    plant = PlantConfig(
        model=true_model,
        thrusters=physical,
        d=vector("disturbance.d", data.get("disturbance", {}).get("d", [0.0, 0.0, 0.0]), 3),
        substeps=int(plant_section.get("substeps", 4)),
    )
    gains = data.get("gains", {})
    observer_kind = one_of("observer", str(data.get("observer", "nonlinear")), OBSERVERS)
    observer = (
        ObserverConfig(np.asarray(gains.get("K0", [5.0, 5.0, 5.0]), float), nominal)
        if observer_kind == "nonlinear"
        else None
    )
    controller = BacksteppingConfig(
        np.asarray(gains.get("K1", [2.0, 2.0, 2.0]), float),
        np.asarray(gains.get("K2", [7.0, 7.0, 7.0]), float),
        nominal,
    )
    allocation = AllocationConfig(
        allocated,
        str(allocation_section.get("method", "clip")),
        tuple(vector("allocation.weights", allocation_section.get("weights", [1, 1, 1]), 3)),
    )
    fuzzy_section = dict(data.get("fuzzy", {}))
    fuzzy_on = bool(fuzzy_section.pop("enabled", False))
    fuzzy = FuzzyConfig(**fuzzy_section) if fuzzy_on else None
    ref_section = dict(data.get("reference_model", {}))
    reference_on = bool(ref_section.pop("enabled", False))
    reference = ReferenceModelConfig(**ref_section) if reference_on else None
    initial = data.get("initial", {})
    return Scenario(
        name=str(data.get("name", name)),
        description=str(data.get("description", "")),
        rate_hz=positive("rate_hz", data.get("rate_hz", 100.0)),
        duration_s=positive("duration_s", data.get("duration_s", 40.0)),
        eta0=_pose(initial, "initial", (0.0, 0.0, 0.0)),
        nu0=vector("initial.nu", initial.get("nu", [0.0, 0.0, 0.0]), 3),
        eta_d=_pose(data.get("setpoint", {}), "setpoint", (0.0, 0.0, 0.0)),
        plant=plant,
        observer=observer,
        controller=controller,
        allocation=allocation,
        observer_thrust=one_of(
            "observer_thrust", str(data.get("observer_thrust", "applied")), THRUST_SOURCES
        ),
        fuzzy=fuzzy,
        reference=reference,
    )


def read_scenario_data(path: str | Path) -> dict[str, Any]:
    """The scenario file as a dict (for variants built by overriding keys)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ValueError(f"{p}: cannot read scenario: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML: {exc}") from exc
    if data is not None and not isinstance(data, dict):
        raise ValueError(f"{p}: scenario must be a mapping, got {type(data).__name__}")
    return data or {}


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
    data = read_scenario_data(p)
    try:
        return scenario_from_dict(data, name=p.stem)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from exc
