"""The controller node's parameter contract and the builder of its core config (ROS-free).

The control law is chosen by `law` from LAWS (backstepping today); each law builds itself from
its own parameters. The fuzzy compensator and the reference model are optional parts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.params import (
    GAP_SPEC,
    REFERENCE_SCALE_SPEC,
    STRANGER_SPEC,
    WINDOW_SPEC,
    ChainInputs,
    NodeContract,
    ParamSpec,
    chain_inputs,
    default_of,
    diagonal,
    flat,
    vessel_model,
    vessel_specs,
)
from dp_common.validation import positive, vector
from dp_control.backstepping import BacksteppingConfig
from dp_control.controller import ControlLaw, ControllerConfig
from dp_control.fuzzy import FuzzyConfig
from dp_control.pid import PidConfig
from dp_control.reference_model import ReferenceModelConfig
from dp_control.sampling import sampled_loop_problem


def _backstepping(v: Mapping[str, Any]) -> ControlLaw:
    return BacksteppingConfig(
        np.asarray(v["gains.K1"], float),
        np.asarray(v["gains.K2"], float),
        vessel_model(v),
        float(v["gains.reference_scale"]),
    )


def _pid(v: Mapping[str, Any]) -> ControlLaw:
    return PidConfig(
        np.asarray(v["pid.omega"], float),
        np.asarray(v["pid.integral_limit_N"], float),
        vessel_model(v),
    )


# law name -> builder from the controller's parameter values
LAWS: dict[str, Callable[[Mapping[str, Any]], ControlLaw]] = {
    "backstepping": _backstepping,
    "pid": _pid,
}
_FUZZY_SCALARS = ("gamma_omega", "K3", "gamma_eps", "K4", "width")
_FUZZY_ARRAYS = ("centers", "scale")
_REFERENCE_ARRAYS = ("omega", "zeta", "v_max", "a_max")


@dataclass(frozen=True, eq=False)
class ControllerSettings(ChainInputs):
    config: ControllerConfig
    initial_setpoint: FloatArray | None  # None: hold the first measured pose
    rate_hz: float = 100.0  # the loop's rate, the plant's: the gains were checked against it
    max_gap_periods: int = 10  # inputs further apart (in sample periods) are a gap
    setpoint_max_step_m: float = 50.0  # a setpoint further from the vessel is refused


def build(v: Mapping[str, Any]) -> ControllerSettings:
    sp = np.asarray(v["initial_setpoint"], float)
    setpoint = None if np.all(np.isnan(sp)) else vector("initial_setpoint", sp, 3)
    fuzzy = (
        FuzzyConfig(
            gamma_omega=v["fuzzy.gamma_omega"],
            K3=v["fuzzy.K3"],
            gamma_eps=v["fuzzy.gamma_eps"],
            K4=v["fuzzy.K4"],
            width=v["fuzzy.width"],
            centers=np.asarray(v["fuzzy.centers"], float),
            scale=np.asarray(v["fuzzy.scale"], float),
        )
        if v["fuzzy.enabled"]
        else None
    )
    reference = (
        ReferenceModelConfig(
            **{k: np.asarray(v[f"reference_model.{k}"], float) for k in _REFERENCE_ARRAYS},
            max_step_s=v["reference_model.max_step_s"],
        )
        if v["reference_model.enabled"]
        else None
    )
    law = LAWS[str(v["law"])](v)
    config = ControllerConfig(law, fuzzy, reference)
    problem = sampled_loop_problem(config, positive("rate_hz", v["rate_hz"]))
    if problem is not None:  # the gains the law was built from, refused with the reason
        raise ValueError(problem + " (docs/sampling.md)")
    return ControllerSettings(
        config,
        setpoint,
        float(v["rate_hz"]),
        int(v["max_gap_periods"]),
        positive("setpoint_max_step_m", v["setpoint_max_step_m"]),
        **chain_inputs(v),
    )


_FUZZY_DOC = {
    "gamma_omega": "weight law gain, eq (26)",
    "K3": "weight leakage, eq (26)",
    "gamma_eps": "eps law gain, eq (28)",
    "K4": "eps leakage, eq (28)",
    "width": "Gaussian width on the scaled axis",
    "centers": "Gaussian centres on the scaled z2 axis",
    "scale": "z2 scale per axis [m/s, m/s, rad/s]",
}
_REFERENCE_DOC = {
    "omega": "natural frequency per DOF [rad/s]",
    "zeta": "damping per DOF",
    "v_max": "reference speed limit [m/s, m/s, rad/s]",
    "a_max": "reference acceleration limit [m/s^2, m/s^2, rad/s^2]",
}

CONTROLLER = NodeContract(
    "controller",
    (
        *vessel_specs("modelled"),
        ParamSpec(
            "law",
            "backstepping",
            "control law: backstepping (eq 12-15, with the observer's d_hat) or pid (baseline)",
            choices=tuple(LAWS),
        ),
        ParamSpec(
            "pid.omega",
            flat(default_of(PidConfig, "omega")),
            "PID bandwidth per DOF [rad/s]: a triple closed-loop pole at -omega",
        ),
        ParamSpec(
            "pid.integral_limit_N",
            flat(default_of(PidConfig, "integral_limit")),
            "anti-windup: |Ki z| <= this per DOF [N, N, N m] (the thrusters' reach)",
        ),
        REFERENCE_SCALE_SPEC,
        ParamSpec(
            "gains.K1",
            diagonal(default_of(BacksteppingConfig, "K1")),
            "K1 of eq (13), diagonal",
            read_only=False,
        ),
        ParamSpec(
            "gains.K2",
            diagonal(default_of(BacksteppingConfig, "K2")),
            "K2 of eq (15)",
            read_only=False,
        ),
        ParamSpec(
            "rate_hz",
            100.0,
            "the loop's sample rate [Hz], the plant's: the gains are checked against it (the "
            "linearised sampled loop must be stable with every pole at Re z > 0; docs/sampling.md)",
            True,
            1.0,
            1000.0,
        ),
        GAP_SPEC,
        WINDOW_SPEC,
        STRANGER_SPEC,
        ParamSpec(
            "setpoint_max_step_m",
            50.0,
            "a setpoint further than this [m] from the vessel's pose (model scale) is refused",
            False,
            1e-3,
            1e6,
        ),
        ParamSpec(
            "initial_setpoint",
            [math.nan] * 3,
            "eta_d [x, y, psi] until a setpoint message arrives; NaN = hold first pose",
        ),
        ParamSpec("fuzzy.enabled", False, "eq (25)-(28) saturation compensation on/off"),
        *(
            ParamSpec(
                f"fuzzy.{k}",
                float(default_of(FuzzyConfig, k)),
                _FUZZY_DOC[k],
                read_only=k == "width",
            )
            for k in _FUZZY_SCALARS
        ),
        *(
            ParamSpec(f"fuzzy.{k}", flat(default_of(FuzzyConfig, k)), _FUZZY_DOC[k])
            for k in _FUZZY_ARRAYS
        ),
        ParamSpec("reference_model.enabled", False, "third-order setpoint filter on/off"),
        *(
            ParamSpec(
                f"reference_model.{k}", flat(default_of(ReferenceModelConfig, k)), _REFERENCE_DOC[k]
            )
            for k in _REFERENCE_ARRAYS
        ),
        ParamSpec(
            "reference_model.max_step_s",
            default_of(ReferenceModelConfig, "max_step_s"),
            "longest Euler sub-step of the reference filter [s]",
        ),
    ),
    build,
)
