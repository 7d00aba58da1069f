"""The plant node's parameter contract and the builder of its core config (ROS-free).

The true vessel (M, D, thruster positions and physical limits), the environment, the initial
state and the HIL timing. Defaults come from the core's config dataclasses.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from dp_common.arrays import FloatArray
from dp_common.params import (
    NodeContract,
    ParamSpec,
    default_of,
    finite_non_negative,
    flat,
    thruster_specs,
    thrusters_from,
    vessel_model,
    vessel_specs,
)
from dp_common.validation import positive, vector
from dp_plant.environment import ConstantDisturbance
from dp_plant.plant import PlantConfig

MODES = ("lockstep", "realtime")


def period_ns(rate_hz: float) -> int:
    """Sample period in integer nanoseconds; stamps are k * period_ns, so they never drift."""
    return round(1e9 / rate_hz)


@dataclass(frozen=True, eq=False)
class PlantSettings:
    config: PlantConfig
    mode: str
    rate_hz: float
    duration_s: float  # 0: run until stopped
    eta0: FloatArray
    nu0: FloatArray
    lockstep_timeout_s: float


def build(v: Mapping[str, Any]) -> PlantSettings:
    return PlantSettings(
        config=PlantConfig(
            model=vessel_model(v),
            thrusters=thrusters_from(v),
            environment=ConstantDisturbance(vector("disturbance.d", v["disturbance.d"], 3)),
            substeps=int(v["substeps"]),
        ),
        mode=str(v["mode"]),
        rate_hz=positive("rate_hz", v["rate_hz"]),
        duration_s=finite_non_negative("duration_s (0 = until stopped)", v["duration_s"]),
        eta0=vector("initial.eta", v["initial.eta"], 3),
        nu0=vector("initial.nu", v["initial.nu"], 3),
        lockstep_timeout_s=positive("lockstep_timeout_s", v["lockstep_timeout_s"]),
    )


PLANT = NodeContract(
    "plant",
    (
        *vessel_specs("true"),
        *thruster_specs("physical limit the plant enforces (eq 22)"),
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
            flat(default_of(ConstantDisturbance, "d")),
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
    ),
    build,
)
