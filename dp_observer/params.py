"""The observer node's parameter contract and the builder of its core config (ROS-free)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from dp_common.choices import values
from dp_common.params import (
    GAP_SPEC,
    REFERENCE_SCALE_SPEC,
    SENSOR_SPECS,
    STRANGER_SPEC,
    WINDOW_SPEC,
    ChainInputs,
    NodeContract,
    ParamSpec,
    chain_inputs,
    default_of,
    diagonal,
    vessel_model,
    vessel_specs,
)
from dp_common.validation import positive, samples_per_measurement, vector
from dp_observer.estimator import KINDS, EstimatorConfig
from dp_observer.observer import ObserverConfig


# The observer's thrust input: what the plant applied (eq 24, B tau_p), what the allocator sent
# to the thrusters (B u: eq 24 as a vessel without thrust measurement has it), or what the
# controller asked for before any saturation (eq 8, B tau_c). The topic table maps each to its
# topic.
class ThrustSource(StrEnum):
    APPLIED = "applied"
    ALLOCATED = "allocated"
    COMMANDED = "commanded"


THRUST_SOURCES = values(ThrustSource)


# Where the position/heading samples come from: the plant's sensor model (sensors/pose), or the
# sensor input node reading a real vessel's equipment (NMEA 0183, NavSatFix + Imu, Odometry).
class SensorSource(StrEnum):
    PLANT = "plant"
    SENSOR_INPUT = "sensor_input"


@dataclass(frozen=True, eq=False)
class ObserverSettings(ChainInputs):
    config: ObserverConfig | None  # None: disabled, d_hat = 0
    thrust_source: ThrustSource
    estimator: EstimatorConfig
    velocity: bool  # a velocity measurement comes on sensors/twist
    rate_hz: float  # the plant's rate: the sensor schedule; the node checks the stamps by it
    max_gap_periods: int = 10  # samples further apart are a gap: the estimators restart
    sensor_source: SensorSource = SensorSource.PLANT


# estimator field -> (parameter after "estimator.", description)
_ESTIMATOR = {
    "wave_period": ("wave_period_s", "T0 of the wave model [s], model scale (w0 = 2 pi / T0)"),
    "wave_damping": ("wave_damping", "damping lambda of the wave model"),
    "notch_damping": ("notch_damping", "zeta_n of the notch (> wave_damping; depth lambda/zeta_n)"),
    "cutoff_ratio": ("cutoff_ratio", "cut-off of the low pass w_c / w0 (> 1)"),
    "bandwidth": ("bandwidth_rad_s", "double pole of the low-frequency error dynamics [rad/s]"),
    "bias_T": ("bias_time_constant_s", "time constant T of the bias estimate [s]"),
}


def estimator_config(v: Mapping[str, Any]) -> EstimatorConfig:
    kind = str(v["estimator.kind"])
    if kind == "auto":
        kind = "passthrough" if v["sensors.ideal"] else "passive"
    if kind == "passthrough" and not v["sensors.velocity"]:
        raise ValueError(
            "estimator.kind passthrough needs a velocity measurement (sensors.velocity): "
            "nothing else gives nu"
        )
    tuning: dict[str, Any] = {f: float(v[f"estimator.{n}"]) for f, (n, _) in _ESTIMATOR.items()}
    return EstimatorConfig(
        model=vessel_model(v),
        kind=kind,
        wave_filter=bool(v["estimator.wave_filter"]),
        velocity_gain=vector("estimator.velocity_gain", v["estimator.velocity_gain"], 3),
        every=samples_per_measurement(
            positive("rate_hz", v["rate_hz"]), float(v["sensors.rate_hz"])
        ),
        **tuning,
    )


def within_nyquist(cfg: ObserverConfig, rate_hz: float) -> None:
    """The observer's bandwidth lambda_max(K0) below the Nyquist frequency pi rate_hz: the
    exact update is stable for any K0, but beyond it each estimate rests on barely one sample
    (the estimate error is that of differencing the velocity measurement; docs/sampling.md)."""
    fastest = float(np.linalg.eigvalsh(cfg.K0).max())
    if fastest > np.pi * rate_hz:
        raise ValueError(
            f"gains.K0: lambda_max(K0) = {fastest:.4g} 1/s is beyond the Nyquist frequency "
            f"pi x {rate_hz:g} Hz = {np.pi * rate_hz:.4g} 1/s of the samples it runs on "
            "(lambda_max(K0) T must be <= pi)"
        )


def build(v: Mapping[str, Any]) -> ObserverSettings:
    cfg = (
        ObserverConfig(
            np.asarray(v["gains.K0"], float),
            vessel_model(v),
            reference_scale=float(v["gains.reference_scale"]),
        )
        if v["enabled"]
        else None
    )
    if cfg is not None:
        within_nyquist(cfg, positive("rate_hz", v["rate_hz"]))
    return ObserverSettings(
        cfg,
        ThrustSource(v["thrust_source"]),
        estimator_config(v),
        bool(v["sensors.velocity"]),
        positive("rate_hz", v["rate_hz"]),
        int(v["max_gap_periods"]),
        SensorSource(v["sensor_source"]),
        **chain_inputs(v),
    )


OBSERVER = NodeContract(
    "observer",
    (
        *vessel_specs("modelled"),
        REFERENCE_SCALE_SPEC,
        ParamSpec(
            "gains.K0",
            diagonal(default_of(ObserverConfig, "K0")),
            "observer gain K0 (eq 7-8): 3 diag or 9 entries",
            read_only=False,
        ),
        ParamSpec("enabled", True, "false: publish d_hat = 0 (controller without observer)"),
        GAP_SPEC,
        WINDOW_SPEC,
        STRANGER_SPEC,
        ParamSpec(
            "thrust_source",
            "applied",
            "applied: B tau_p from thrust/applied (eq 24); allocated: B u from thrust/allocated"
            " (eq 24 without a thrust measurement); commanded: control/wrench (eq 8)",
            choices=THRUST_SOURCES,
        ),
        ParamSpec(
            "sensor_source",
            "plant",
            "plant: sensors/pose, the plant's sensor model; sensor_input: input/pose, the sensor "
            "input node's samples from a vessel's equipment (NMEA 0183, NavSatFix + Imu)",
            choices=values(SensorSource),
        ),
        ParamSpec(
            "rate_hz",
            100.0,
            "the plant's sample rate [Hz] (the sensor schedule)",
            True,
            1.0,
            1000.0,
        ),
        *SENSOR_SPECS,
        ParamSpec(
            "estimator.kind",
            "auto",
            "auto (passthrough with ideal sensors, else passive), passthrough (the measurement, "
            "held between fixes), passive (Fossen & Strand 1999 observer)",
            choices=("auto", *KINDS),
        ),
        ParamSpec(
            "estimator.wave_filter",
            bool(default_of(EstimatorConfig, "wave_filter")),
            "the passive observer's wave-frequency model (the notch at w0); false: low pass only",
        ),
        *(
            ParamSpec(f"estimator.{n}", float(default_of(EstimatorConfig, f)), doc)
            for f, (n, doc) in _ESTIMATOR.items()
        ),
        ParamSpec(
            "estimator.velocity_gain",
            [float(g) for g in default_of(EstimatorConfig, "velocity_gain")],
            "injection of a velocity measurement, K5 = M diag(this) [1/s]",
        ),
    ),
    build,
)
