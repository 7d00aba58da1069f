"""The plant node's parameter contract and the builder of its core config (ROS-free).

The true vessel (M, D, thruster positions and physical limits), the environment, the initial
state and the HIL timing. Defaults come from the core's config dataclasses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.choices import Mode, values
from dp_common.params import (
    SENSOR_SPECS,
    STRANGER_SPEC,
    WINDOW_SPEC,
    ChainInputs,
    NodeContract,
    ParamSpec,
    chain_inputs,
    default_of,
    finite_non_negative,
    flat,
    thruster_specs,
    thrusters_from,
    vessel_model,
    vessel_specs,
)
from dp_common.validation import positive, samples_per_measurement, vector
from dp_plant.environment import Bias, Current, Froude, Waves, Weather, Wind
from dp_plant.plant import PlantConfig
from dp_plant.plausibility import Plausible, plausible_load
from dp_plant.sensors import SensorConfig


class TimeoutAction(StrEnum):
    """What the thrusters do after command_timeout_periods without a valid command."""

    ZERO = "zero"  # the safe state
    HOLD = "hold"


class SensorFault(StrEnum):
    """What a failing position reference sends on sensors/pose while injected (the truth is
    untouched)."""

    NONE = "none"
    NAN = "nan"
    ABSURD = "absurd"
    ZERO_QUATERNION = "zero_quaternion"
    STALE_STAMP = "stale_stamp"
    FUTURE_STAMP = "future_stamp"


class CommandTiming(StrEnum):
    """Which thrust command a period applies: the one for its own sample (the chain's answer,
    matched by stamp), or (realtime) the latest valid one received before its end, whatever its
    stamp: a DP computer on its own clock, through the UDP command datagram."""

    SAMPLE = "sample"
    LATEST = "latest"


COMMAND_SOURCES = ("allocator", "commands_udp")
MODES = values(Mode)
TIMEOUT_ACTIONS = values(TimeoutAction)
SENSOR_FAULTS = values(SensorFault)
STALE_S, FUTURE_S = 10.0, 1e6  # the stamp offsets of stale_stamp and future_stamp


@dataclass(frozen=True, eq=False)
class PlantSettings(ChainInputs):
    config: PlantConfig
    mode: Mode
    rate_hz: float
    duration_s: float  # 0: run until stopped
    eta0: FloatArray
    nu0: FloatArray
    lockstep_timeout_s: float
    seed: int  # of every random process of the environment and of the sensors
    sensors: SensorConfig
    command_timeout_periods: int = 3  # realtime: periods without a valid command -> safe action
    command_timeout_action: TimeoutAction = TimeoutAction.ZERO  # zero thrust, or hold the last
    inject_sensor_fault: SensorFault = SensorFault.NONE  # fault injection on sensors/pose
    failed: FloatArray | None = None  # failed_thrusters as a mask (None: every one works)
    thrust_feedback: bool = False  # publish thrust/feedback every sample
    command_source: str = "allocator"  # the one node thrust/command may come from
    command_timing: CommandTiming = CommandTiming.SAMPLE
    wait_for_recorder: bool = False  # activation waits for a recorder on every plant topic
    plausible: Plausible = field(default_factory=Plausible)  # beyond it: a failed run


def sensor_config(v: Mapping[str, Any]) -> SensorConfig:
    """The sensors from their parameters (degrees -> radians)."""
    rate = positive("rate_hz", v["rate_hz"])
    bias = vector("sensors.position_bias_m", v["sensors.position_bias_m"], 2)
    vel = vector("sensors.velocity_noise", v["sensors.velocity_noise"], 3)
    return SensorConfig(
        ideal=bool(v["sensors.ideal"]),
        every=samples_per_measurement(rate, float(v["sensors.rate_hz"])),
        noise_std=np.array(
            [
                finite_non_negative("sensors.position_noise_m", v["sensors.position_noise_m"]),
                finite_non_negative("sensors.position_noise_m", v["sensors.position_noise_m"]),
                math.radians(
                    finite_non_negative("sensors.heading_noise_deg", v["sensors.heading_noise_deg"])
                ),
            ]
        ),
        bias=np.array([bias[0], bias[1], math.radians(float(v["sensors.heading_bias_deg"]))]),
        dropout=float(v["sensors.dropout_probability"]),
        velocity=bool(v["sensors.velocity"]),
        velocity_std=np.array([vel[0], vel[1], math.radians(vel[2])]),
    )


NO_FAILURES = "none"


def failure_schedule(entries: Sequence[str]) -> tuple[tuple[float, tuple[str, ...]], ...]:
    """'AT_S:NAME[+NAME...]' entries -> ((at, names), ...) in time order."""
    out = []
    for entry in entries:
        if entry.strip() == NO_FAILURES:
            continue
        at, sep, names = entry.partition(":")
        try:
            when = float(at)
        except ValueError:
            when = math.nan
        lost = tuple(n.strip() for n in names.split("+") if n.strip())
        if not sep or not lost or not math.isfinite(when):
            raise ValueError(f"failures: expected 'AT_S:NAME[+NAME...]', got {entry!r}")
        out.append((when, lost))
    return tuple(sorted(out))


def failed_mask(names: Sequence[str], thrusters: Sequence[str]) -> FloatArray | None:
    """failed_thrusters' value as a mask over the thrusters (None: every one works); an
    unknown name is an error naming the thrusters there are."""
    lost = {n for n in names if n != NO_FAILURES}
    unknown = sorted(lost - set(thrusters))
    if unknown:
        raise ValueError(f"failed_thrusters: {unknown} are not thrusters of {list(thrusters)}")
    return np.array([t in lost for t in thrusters]) if lost else None


def _timing(v: Mapping[str, Any]) -> CommandTiming:
    timing = CommandTiming(v["command_timing"])
    if timing == CommandTiming.LATEST and v["mode"] == Mode.LOCKSTEP:
        raise ValueError("command_timing latest needs mode realtime (lockstep steps per command)")
    return timing


def build(v: Mapping[str, Any]) -> PlantSettings:
    model = vessel_model(v)
    d = plausible_load("disturbance.d", vector("disturbance.d", v["disturbance.d"], 3), model)
    sigma = plausible_load("bias.sigma", vector("bias.sigma", v["bias.sigma"], 3), model)
    return PlantSettings(
        config=PlantConfig(
            model=model,
            thrusters=thrusters_from(v),
            environment=Weather(
                d=d,
                bias=Bias(sigma, v["bias.time_constant_s"]),
                current=Current(**_fields(v, "current", _CURRENT)),
                wind=Wind(**_fields(v, "wind", _WIND)),
                waves=Waves(**_fields(v, "waves", _WAVES), components=int(v["waves.components"])),
                froude=Froude(v["environment.scale"]),
            ),
            substeps=int(v["substeps"]),
            failures=failure_schedule(v["failures"]),
            track=bool(v["thrust_feedback"]),
        ),
        mode=Mode(v["mode"]),
        rate_hz=positive("rate_hz", v["rate_hz"]),
        duration_s=finite_non_negative("duration_s (0 = until stopped)", v["duration_s"]),
        eta0=vector("initial.eta", v["initial.eta"], 3),
        nu0=vector("initial.nu", v["initial.nu"], 3),
        lockstep_timeout_s=positive("lockstep_timeout_s", v["lockstep_timeout_s"]),
        seed=int(v["environment.seed"]),
        sensors=sensor_config(v),
        command_timeout_periods=int(v["command_timeout_periods"]),
        command_timeout_action=TimeoutAction(v["command_timeout_action"]),
        inject_sensor_fault=SensorFault(v["inject_sensor_fault"]),
        failed=failed_mask(v["failed_thrusters"], [str(n) for n in v["thrusters.names"]]),
        thrust_feedback=bool(v["thrust_feedback"]),
        command_source=str(v["command_source"]),
        command_timing=_timing(v),
        wait_for_recorder=bool(v["wait_for_recorder"]),
        **chain_inputs(v),
        plausible=Plausible(**{k: float(v[f"plausible.{k}"]) for k in _PLAUSIBLE}),
    )


_PLAUSIBLE = {
    "max_distance_m": "the run fails when the vessel is further than this from its start [m]",
    "max_speed_mps": "the run fails when the vessel's speed through the water exceeds this [m/s]",
    "max_yaw_rate_deg_s": "the run fails when the vessel's yaw rate exceeds this [deg/s]",
}


# Wind field -> (parameter name after "wind.", description); full scale like a sea state
_WIND = {
    "speed": ("speed_mps", "mean wind speed [m/s], full scale; 0 with no gust = no wind"),
    "direction": ("direction_deg", "direction the wind blows towards [deg, NED]"),
    "gust_sigma": ("gust_sigma_mps", "std of the Gauss-Markov gust [m/s], full scale"),
    "gust_T": ("gust_time_constant_s", "gust time constant [s], full scale"),
    "c_x": ("c_x", "surge coefficient: C_X = -c_x cos(gamma) (Fossen 2021 sec. 10.1.1)"),
    "c_y": ("c_y", "sway coefficient: C_Y = c_y sin(gamma)"),
    "c_n": ("c_n", "yaw coefficient: C_N = c_n sin(2 gamma)"),
    "frontal_area": ("frontal_area_m2", "frontal projected area A_F [m^2], full scale"),
    "lateral_area": ("lateral_area_m2", "lateral projected area A_L [m^2], full scale"),
    "length": ("length_m", "length overall [m], full scale"),
    "air_density": ("air_density", "air density [kg/m^3]"),
}
# Waves field -> (parameter name after "waves.", description); full scale like a sea state
_WAVES = {
    "hs": ("hs_m", f"significant wave height [m], full scale, 0..{Waves.MAX_HS:g}; 0 = no waves"),
    "tp": ("tp_s", f"peak period [s], full scale, {Waves.TP_RANGE[0]:g}..{Waves.TP_RANGE[1]:g}"),
    "gamma": ("gamma", "JONSWAP peak enhancement, 1..7 (3.3: JONSWAP, 1: Pierson-Moskowitz)"),
    "direction": ("direction_deg", "direction the waves travel towards [deg, NED]"),
    "low": ("band_low", "lowest component frequency / peak frequency"),
    "high": ("band_high", "highest component frequency / peak frequency"),
    "c_x": ("drift_c_x", "surge drift coefficient: F_x = rho g |Z|^2/2 c_x B cos(beta)"),
    "c_y": ("drift_c_y", "sway drift coefficient: F_y = rho g |Z|^2/2 c_y L sin(beta)"),
    "c_n": ("drift_c_n", "yaw drift coefficient: N = rho g |Z|^2/2 c_n L^2 sin(2 beta)"),
    "length": ("length_m", "ship length for the drift and the motion [m], full scale"),
    "beam": ("beam_m", "ship beam for the surge drift [m], full scale"),
}
_DEG = ("direction", "direction_sigma")


def _fields(
    v: Mapping[str, Any], prefix: str, table: dict[str, tuple[str, str]]
) -> dict[str, float]:
    """Core fields from their parameters (degrees -> radians where the parameter says _deg)."""
    return {
        f: math.radians(v[f"{prefix}.{n}"]) if f in _DEG else float(v[f"{prefix}.{n}"])
        for f, (n, _) in table.items()
    }


def _full_scale(cls: type, name: str) -> float:
    """A core default as its parameter states it (degrees where the parameter says _deg)."""
    value = float(default_of(cls, name))
    return math.degrees(value) if name in _DEG else value


_CURRENT = {
    "speed": ("speed_mps", "mean current speed [m/s], full scale; 0 with no variation = none"),
    "direction": ("direction_deg", "direction the current sets towards [deg, NED]"),
    "speed_sigma": ("speed_sigma_mps", "std of the Gauss-Markov speed variation [m/s], full scale"),
    "speed_T": ("speed_time_constant_s", "time constant of the speed variation [s], full scale"),
    "direction_sigma": ("direction_sigma_deg", "std of the direction variation [deg]"),
    "direction_T": ("direction_time_constant_s", "time constant of the direction variation [s]"),
    "max_speed": ("max_speed_mps", "the speed is clamped to [0, this] [m/s], full scale"),
}


PLANT = NodeContract(
    "plant",
    (
        *vessel_specs("true"),
        *thruster_specs("physical limit the plant enforces (eq 22)"),
        WINDOW_SPEC,
        ParamSpec(
            "mode",
            "realtime",
            "lockstep (owns /clock, waits for each command) or realtime",
            choices=MODES,
        ),
        ParamSpec(
            "rate_hz", 100.0, "sample rate of the sensor/command loop [Hz]", True, 1.0, 1000.0
        ),
        ParamSpec("duration_s", 0.0, "stop stepping after this sim time [s]; 0 = never", True, 0.0),
        ParamSpec(
            "substeps",
            default_of(PlantConfig, "substeps"),
            "RK4 sub-steps per sample",
            True,
            1,
            1000,
        ),
        ParamSpec(
            "disturbance.d",
            flat(default_of(Weather, "d")),
            "constant body-frame disturbance [N, N, N m]; at most the force that accelerates the "
            "free hull by 1 g (g M_ii per axis)",
            read_only=False,
        ),
        ParamSpec("initial.eta", [0.0, 0.0, 0.0], "initial [x, y, psi] in world_ned [m, m, rad]"),
        ParamSpec("initial.nu", [0.0, 0.0, 0.0], "initial [u, v, r] in base_link_frd"),
        ParamSpec("environment.seed", 0, "seed of the environment's random processes", True, 0),
        ParamSpec(
            "environment.scale",
            float(default_of(Froude, "scale")),
            "Froude scale 1:scale of the model ship; current and wind are given at full scale",
            True,
            1.0,
        ),
        ParamSpec(
            "bias.sigma",
            flat(default_of(Bias, "sigma")),
            "std of the Gauss-Markov bias around disturbance.d [N, N, N m], model scale",
        ),
        ParamSpec(
            "bias.time_constant_s",
            float(default_of(Bias, "T")),
            "bias time constant [s], model scale (the paper's d generalised)",
        ),
        *(
            ParamSpec(f"current.{name}", _full_scale(Current, f), doc)
            for f, (name, doc) in _CURRENT.items()
        ),
        *(ParamSpec(f"wind.{name}", _full_scale(Wind, f), doc) for f, (name, doc) in _WIND.items()),
        *(
            ParamSpec(f"waves.{name}", _full_scale(Waves, f), doc)
            for f, (name, doc) in _WAVES.items()
        ),
        ParamSpec(
            "waves.components",
            int(default_of(Waves, "components")),
            "number of wave components (random phases, random frequencies within equal bins)",
            True,
            1,
            1000,
        ),
        *SENSOR_SPECS,
        ParamSpec(
            "sensors.position_noise_m", 0.0, "std of the position noise [m], model scale", True, 0.0
        ),
        ParamSpec("sensors.heading_noise_deg", 0.0, "std of the heading noise [deg]", True, 0.0),
        ParamSpec("sensors.position_bias_m", [0.0, 0.0], "constant position bias [m, m]"),
        ParamSpec("sensors.heading_bias_deg", 0.0, "constant heading bias [deg]"),
        ParamSpec(
            "sensors.dropout_probability",
            0.0,
            "probability that a sensor sample has no fix (never the first)",
            True,
            0.0,
            0.99,
        ),
        ParamSpec(
            "sensors.velocity_noise",
            [0.0, 0.0, 0.0],
            "std of the velocity sensor's noise [m/s, m/s, deg/s] (DVL u, v; gyro r)",
        ),
        ParamSpec(
            "command_timeout_periods",
            3,
            "realtime watchdog: after this many periods without a valid thrust command the "
            "plant takes command_timeout_action and reports ERROR, until commands return",
            True,
            1,
            1000,
        ),
        ParamSpec(
            "command_timeout_action",
            "zero",
            "what the thrusters do when the command watchdog fires: zero (safe state) or hold",
            choices=TIMEOUT_ACTIONS,
        ),
        STRANGER_SPEC,
        ParamSpec(
            "command_source",
            "allocator",
            "the one node of this namespace thrust/command may come from: the allocator, or "
            "commands_udp (a DP computer's UDP command datagrams, dp_plant/command_udp_node.py)",
            choices=COMMAND_SOURCES,
        ),
        ParamSpec(
            "command_timing",
            "sample",
            "sample: a period applies the command for its own sample (by stamp); latest "
            "(realtime): the latest valid command received before its end, whatever its stamp",
            choices=values(CommandTiming),
        ),
        ParamSpec(
            "thrust_feedback",
            False,
            "publish thrust/feedback every sample: what each working thruster delivers "
            "(effort [N]) at its angle (position [rad]); a failed one is left out",
        ),
        ParamSpec(
            "failures",
            [NO_FAILURES],
            "timed thruster failures 'AT_S:NAME[+NAME...]' (a group: the thrusters one fault "
            "takes out), e.g. ['20:bow', '35.5:t1+t2']; 'none': none",
        ),
        ParamSpec(
            "failed_thrusters",
            [NO_FAILURES],
            "thrusters lost now (HIL rehearsal), settable while running: `ros2 param set "
            '/cs2/plant failed_thrusters "[bow]"`; the plant stops them, its feedback says '
            "so; 'none' (or []): every thruster works",
            read_only=False,
            runtime_only=True,
        ),
        ParamSpec(
            "inject_sensor_fault",
            "none",
            "fault injection (HIL rehearsal), settable while running: what sensors/pose carries "
            "instead of the measurement: nan (x), absurd (x = 1e12 m), zero_quaternion, "
            "stale_stamp (10 s old), future_stamp (1e6 s ahead); none = the measurement",
            read_only=False,
            choices=SENSOR_FAULTS,
            runtime_only=True,
        ),
        ParamSpec(
            "wait_for_recorder",
            False,
            "activation waits until one more reader than the graph's own (a recorder) reads "
            "every topic the plant publishes, so a bag misses no sample (ros2 launch record:=true)",
        ),
        *(
            ParamSpec(f"plausible.{k}", float(default_of(Plausible, k)), doc, True, 1e-3)
            for k, doc in _PLAUSIBLE.items()
        ),
        ParamSpec(
            "lockstep_timeout_s",
            5.0,
            "report a missing command after this wall time [s]",
            True,
            0.01,
            3600.0,
        ),
    ),
    build,
)
