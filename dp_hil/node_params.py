"""The parameter contract of the four nodes, and the scenario -> parameters mapping.

ROS-free, so the launcher, the params files and the tests share one definition. Matrices are
double arrays of 3 (diagonal) or 9 (row-major) entries; angles are radians; thrusters are
parallel arrays indexed like `thrusters.names`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from dp_allocation.allocation import METHODS, AllocationConfig
from dp_common.arrays import FloatArray
from dp_common.params import NodeContract, ParamSpec
from dp_common.thrusters import CS2_THRUSTERS, Thruster
from dp_common.validation import one_of, positive, vector
from dp_common.vessel import CS2_D_DIAG, CS2_M_DIAG, VesselModel
from dp_control.backstepping import BacksteppingConfig
from dp_control.controller import ControllerConfig
from dp_control.fuzzy import FuzzyConfig
from dp_control.reference_model import ReferenceModelConfig
from dp_hil.scenario.scenario import THRUST_SOURCES, Scenario
from dp_observer.observer import ObserverConfig
from dp_plant.plant import PlantConfig

MODES = ("lockstep", "realtime")
NODE_NAMES = ("plant", "observer", "controller", "allocator")

_VESSEL = (
    ParamSpec(
        "vessel.M", list(CS2_M_DIAG), "inertia M incl. added mass: 3 diagonal or 9 row-major"
    ),
    ParamSpec("vessel.D", list(CS2_D_DIAG), "linear damping D: 3 diagonal or 9 row-major"),
)


def _thruster_specs(limit_meaning: str) -> tuple[ParamSpec, ...]:
    return (
        ParamSpec("thrusters.names", [t.name for t in CS2_THRUSTERS], "thruster names, in order"),
        ParamSpec("thrusters.x", [t.x for t in CS2_THRUSTERS], "x of each thruster from CG [m]"),
        ParamSpec("thrusters.y", [t.y for t in CS2_THRUSTERS], "y (starboard) from CG [m]"),
        ParamSpec("thrusters.axis", [t.axis for t in CS2_THRUSTERS], "surge or sway per thruster"),
        ParamSpec(
            "thrusters.max_thrust_N",
            [math.inf] * len(CS2_THRUSTERS),
            f"|T| limit [N]: {limit_meaning}",
        ),
    )


def _model(v: Mapping[str, Any]) -> VesselModel:
    return VesselModel(np.asarray(v["vessel.M"], float), np.asarray(v["vessel.D"], float))


def _thrusters(v: Mapping[str, Any]) -> tuple[Thruster, ...]:
    names = list(v["thrusters.names"])
    arrays = {k: list(v[f"thrusters.{k}"]) for k in ("x", "y", "axis", "max_thrust_N")}
    for key, values in arrays.items():
        if len(values) != len(names):
            raise ValueError(
                f"thrusters.{key}: expected {len(names)} entries (one per thrusters.names), "
                f"got {len(values)}"
            )
    return tuple(
        Thruster(str(n), float(x), float(y), str(a), float(m))
        for n, x, y, a, m in zip(
            names, arrays["x"], arrays["y"], arrays["axis"], arrays["max_thrust_N"], strict=True
        )
    )


@dataclass(frozen=True, eq=False)
class PlantSettings:
    config: PlantConfig
    mode: str
    rate_hz: float
    duration_s: float  # 0: run until stopped
    eta0: FloatArray
    nu0: FloatArray
    lockstep_timeout_s: float
    autostart: bool


def _plant(v: Mapping[str, Any]) -> PlantSettings:
    duration = float(v["duration_s"])
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ValueError(f"duration_s must be >= 0 (0 = until stopped), got {duration!r}")
    return PlantSettings(
        config=PlantConfig(
            model=_model(v),
            thrusters=_thrusters(v),
            d=vector("disturbance.d", v["disturbance.d"], 3),
            substeps=int(v["substeps"]),
        ),
        mode=one_of("mode", str(v["mode"]), MODES),
        rate_hz=positive("rate_hz", v["rate_hz"]),
        duration_s=duration,
        eta0=vector("initial.eta", v["initial.eta"], 3),
        nu0=vector("initial.nu", v["initial.nu"], 3),
        lockstep_timeout_s=positive("lockstep_timeout_s", v["lockstep_timeout_s"]),
        autostart=bool(v["autostart"]),
    )


PLANT = NodeContract(
    "plant",
    (
        *_VESSEL,
        *_thruster_specs("physical limit the plant enforces (eq 22)"),
        ParamSpec("mode", "realtime", "lockstep (owns /clock, waits for each command) or realtime"),
        ParamSpec(
            "rate_hz", 100.0, "sample rate of the sensor/command loop [Hz]", True, 1.0, 1000.0
        ),
        ParamSpec("duration_s", 0.0, "stop stepping after this sim time [s]; 0 = never", True, 0.0),
        ParamSpec("substeps", 4, "RK4 sub-steps per sample", True, 1, 1000),
        ParamSpec(
            "disturbance.d",
            [0.0, 0.0, 0.0],
            "constant body-frame disturbance [N, N, N m]",
            read_only=False,
        ),
        ParamSpec("initial.eta", [0.0, 0.0, 0.0], "initial [x, y, psi] in world_ned [m, m, rad]"),
        ParamSpec("initial.nu", [0.0, 0.0, 0.0], "initial [u, v, r] in base_link_frd"),
        ParamSpec(
            "lockstep_timeout_s",
            5.0,
            "report a missing command after this wall time [s]",
            True,
            0.01,
            3600.0,
        ),
        ParamSpec("autostart", True, "start stepping once the graph is connected (else ~/start)"),
    ),
    _plant,
)


@dataclass(frozen=True, eq=False)
class ObserverSettings:
    config: ObserverConfig | None  # None: disabled, d_hat = 0
    thrust_source: str


def _observer(v: Mapping[str, Any]) -> ObserverSettings:
    cfg = ObserverConfig(np.asarray(v["gains.K0"], float), _model(v)) if v["enabled"] else None
    return ObserverSettings(cfg, one_of("thrust_source", str(v["thrust_source"]), THRUST_SOURCES))


OBSERVER = NodeContract(
    "observer",
    (
        *_VESSEL,
        ParamSpec(
            "gains.K0",
            [5.0, 5.0, 5.0],
            "observer gain K0 (eq 7-8): 3 diag or 9 entries",
            read_only=False,
        ),
        ParamSpec("enabled", True, "false: publish d_hat = 0 (controller without observer)"),
        ParamSpec(
            "thrust_source",
            "applied",
            "applied: B tau_p from thrust/applied (eq 24); allocated: B u from thrust/allocated"
            " (eq 24 without a thrust measurement); commanded: control/wrench (eq 8)",
        ),
    ),
    _observer,
)


@dataclass(frozen=True, eq=False)
class ControllerSettings:
    config: ControllerConfig
    initial_setpoint: FloatArray | None  # None: hold the first measured pose


_FUZZY_DEFAULTS = FuzzyConfig()
_REFERENCE_DEFAULTS = ReferenceModelConfig()


def _controller(v: Mapping[str, Any]) -> ControllerSettings:
    sp = np.asarray(v["initial_setpoint"], float)
    setpoint = None if np.all(np.isnan(sp)) else vector("initial_setpoint", sp, 3)
    law = BacksteppingConfig(
        np.asarray(v["gains.K1"], float), np.asarray(v["gains.K2"], float), _model(v)
    )
    fuzzy = (
        FuzzyConfig(
            **{k: v[f"fuzzy.{k}"] for k in ("gamma_omega", "K3", "gamma_eps", "K4", "width")},
            centers=np.asarray(v["fuzzy.centers"], float),
            scale=np.asarray(v["fuzzy.scale"], float),
        )
        if v["fuzzy.enabled"]
        else None
    )
    reference = (
        ReferenceModelConfig(
            **{
                k: np.asarray(v[f"reference_model.{k}"], float)
                for k in ("omega", "zeta", "v_max", "a_max")
            }
        )
        if v["reference_model.enabled"]
        else None
    )
    return ControllerSettings(ControllerConfig(law, fuzzy, reference), setpoint)


CONTROLLER = NodeContract(
    "controller",
    (
        *_VESSEL,
        ParamSpec("gains.K1", [2.0, 2.0, 2.0], "K1 of eq (13), diagonal", read_only=False),
        ParamSpec("gains.K2", [7.0, 7.0, 7.0], "K2 of eq (15)", read_only=False),
        ParamSpec(
            "initial_setpoint",
            [math.nan] * 3,
            "eta_d [x, y, psi] until a setpoint message arrives; NaN = hold first pose",
        ),
        ParamSpec("fuzzy.enabled", False, "eq (25)-(28) saturation compensation on/off"),
        ParamSpec(
            "fuzzy.gamma_omega",
            _FUZZY_DEFAULTS.gamma_omega,
            "weight law gain, eq (26)",
            read_only=False,
        ),
        ParamSpec("fuzzy.K3", _FUZZY_DEFAULTS.K3, "weight leakage, eq (26)", read_only=False),
        ParamSpec(
            "fuzzy.gamma_eps", _FUZZY_DEFAULTS.gamma_eps, "eps law gain, eq (28)", read_only=False
        ),
        ParamSpec("fuzzy.K4", _FUZZY_DEFAULTS.K4, "eps leakage, eq (28)", read_only=False),
        ParamSpec(
            "fuzzy.centers",
            _FUZZY_DEFAULTS.centers.tolist(),
            "Gaussian centres on the scaled z2 axis",
        ),
        ParamSpec("fuzzy.width", _FUZZY_DEFAULTS.width, "Gaussian width on the scaled axis"),
        ParamSpec(
            "fuzzy.scale", _FUZZY_DEFAULTS.scale.tolist(), "z2 scale per axis [m/s, m/s, rad/s]"
        ),
        ParamSpec("reference_model.enabled", False, "third-order setpoint filter on/off"),
        ParamSpec(
            "reference_model.omega",
            _REFERENCE_DEFAULTS.omega.tolist(),
            "natural frequency per DOF [rad/s]",
        ),
        ParamSpec("reference_model.zeta", _REFERENCE_DEFAULTS.zeta.tolist(), "damping per DOF"),
        ParamSpec(
            "reference_model.v_max",
            _REFERENCE_DEFAULTS.v_max.tolist(),
            "reference speed limit [m/s, m/s, rad/s]",
        ),
        ParamSpec(
            "reference_model.a_max",
            _REFERENCE_DEFAULTS.a_max.tolist(),
            "reference acceleration limit [m/s^2, m/s^2, rad/s^2]",
        ),
    ),
    _controller,
)


@dataclass(frozen=True)
class AllocatorSettings:
    config: AllocationConfig
    publish_allocated: bool  # B u on thrust/allocated, for an observer fed what was sent


def _allocator(v: Mapping[str, Any]) -> AllocatorSettings:
    cfg = AllocationConfig(
        _thrusters(v),
        one_of("allocation.method", str(v["allocation.method"]), METHODS),
        tuple(vector("allocation.weights", v["allocation.weights"], 3)),
    )
    return AllocatorSettings(cfg, bool(v["publish_allocated"]))


ALLOCATOR = NodeContract(
    "allocator",
    (
        *_thruster_specs("allocation limit (may differ from the physical one)"),
        ParamSpec(
            "allocation.weights",
            [1.0, 1.0, 1.0],
            "qp priorities on X, Y, N (e.g. [1, 1, 10]: heading first)",
            read_only=False,
        ),
        ParamSpec(
            "allocation.method",
            "clip",
            "clip (eq 22 per thruster), scale (keep direction) or qp (box least squares)",
            read_only=False,
        ),
        ParamSpec(
            "publish_allocated",
            False,
            "publish B u on thrust/allocated (for an observer with thrust_source 'allocated')",
        ),
    ),
    _allocator,
)


@dataclass(frozen=True)
class RecorderSettings:
    output: str
    topics: tuple[str, ...]  # empty: every topic of the namespace, plus /clock, /diagnostics
    flush_period_s: float
    run_info: str  # YAML describing the run, stored in the bag (MCAP metadata "dp_hil")


def _recorder(v: Mapping[str, Any]) -> RecorderSettings:
    if not str(v["output"]):
        raise ValueError("output must name the bag directory to write")
    return RecorderSettings(
        output=str(v["output"]),
        topics=tuple(str(t) for t in v["topics"] if str(t)),
        flush_period_s=positive("flush_period_s", v["flush_period_s"]),
        run_info=str(v["run_info"]),
    )


RECORDER = NodeContract(
    "recorder",
    (
        ParamSpec("output", "", "bag directory to create (rosbag2 layout: metadata.yaml + .mcap)"),
        ParamSpec("topics", [""], "topics to record; [''] = the namespace + /clock, /diagnostics"),
        ParamSpec(
            "flush_period_s",
            0.5,
            "close the MCAP chunk and flush at least this often [s]",
            True,
            0.01,
            60.0,
        ),
        ParamSpec("run_info", "", "YAML description of the run, stored in the bag"),
    ),
    _recorder,
)

CONTRACTS: dict[str, NodeContract[Any]] = {
    "plant": PLANT,
    "observer": OBSERVER,
    "controller": CONTROLLER,
    "allocator": ALLOCATOR,
}


def _matrix_param(a: FloatArray) -> list[float]:
    return [float(x) for x in np.asarray(a).reshape(-1)]


def _thruster_params(thrusters: tuple[Thruster, ...]) -> dict[str, Any]:
    return {
        "thrusters.names": [t.name for t in thrusters],
        "thrusters.x": [float(t.x) for t in thrusters],
        "thrusters.y": [float(t.y) for t in thrusters],
        "thrusters.axis": [t.axis for t in thrusters],
        "thrusters.max_thrust_N": [float(t.max_thrust_N) for t in thrusters],
    }


def _fuzzy_params(cfg: FuzzyConfig | None) -> dict[str, Any]:
    c = cfg or _FUZZY_DEFAULTS
    return {
        "fuzzy.enabled": cfg is not None,
        **{f"fuzzy.{k}": float(getattr(c, k)) for k in ("gamma_omega", "K3", "gamma_eps", "K4")},
        "fuzzy.centers": _matrix_param(c.centers),
        "fuzzy.width": float(c.width),
        "fuzzy.scale": _matrix_param(c.scale),
    }


def _reference_params(cfg: ReferenceModelConfig | None) -> dict[str, Any]:
    c = cfg or _REFERENCE_DEFAULTS
    return {
        "reference_model.enabled": cfg is not None,
        **{
            f"reference_model.{k}": _matrix_param(getattr(c, k))
            for k in ("omega", "zeta", "v_max", "a_max")
        },
    }


def scenario_parameters(
    scn: Scenario, mode: str, autostart: bool = False
) -> dict[str, dict[str, Any]]:
    """Per-node parameter values that make the graph run exactly the scenario.

    autostart False: the plant waits for ~/start (the launcher calls it once the graph is
    connected); True: it starts by itself once the control side is discovered (ros2 run/launch).
    """
    one_of("mode", mode, MODES)
    nominal = scn.controller.model
    vessel = {"vessel.M": _matrix_param(nominal.M), "vessel.D": _matrix_param(nominal.D)}
    plant_model = scn.plant.model
    observer_gain = scn.observer.K0 if scn.observer is not None else np.diag([5.0, 5.0, 5.0])
    return {
        "plant": {
            "vessel.M": _matrix_param(plant_model.M),
            "vessel.D": _matrix_param(plant_model.D),
            **_thruster_params(scn.plant.thrusters),
            "mode": mode,
            "rate_hz": float(scn.rate_hz),
            "duration_s": float(scn.duration_s),
            "substeps": int(scn.plant.substeps),
            "disturbance.d": _matrix_param(scn.plant.d),
            "initial.eta": _matrix_param(scn.eta0),
            "initial.nu": _matrix_param(scn.nu0),
            "lockstep_timeout_s": 5.0,
            "autostart": autostart,
        },
        "observer": {
            **vessel,
            "gains.K0": _matrix_param(observer_gain),
            "enabled": scn.observer is not None,
            "thrust_source": scn.observer_thrust,
        },
        "controller": {
            **vessel,
            "gains.K1": _matrix_param(scn.controller.K1),
            "gains.K2": _matrix_param(scn.controller.K2),
            "initial_setpoint": _matrix_param(scn.eta_d),
            **_fuzzy_params(scn.fuzzy),
            **_reference_params(scn.reference),
        },
        "allocator": {
            **_thruster_params(scn.allocation.thrusters),
            "allocation.weights": list(scn.allocation.weights),
            "allocation.method": scn.allocation.method,
            "publish_allocated": scn.observer_thrust == "allocated",
        },
    }


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's params-file parser refuses YAML aliases, which shared lists would produce."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def params_yaml(data: dict[str, Any]) -> str:
    return yaml.dump(data, Dumper=_NoAliasDumper, sort_keys=False, default_flow_style=None)


def params_file_data(
    params_by_node: dict[str, dict[str, Any]], namespace: str = "/**", use_sim_time: bool = False
) -> dict[str, Any]:
    """`--params-file` content: one `<namespace>/<node>: ros__parameters:` section per node."""
    ns = namespace.rstrip("/")
    return {
        f"{ns}/{node}": {"ros__parameters": {**values, "use_sim_time": use_sim_time}}
        for node, values in params_by_node.items()
    }
