"""What the plant tells the graph about its run, as one typed record (ROS-free): the plant node
publishes it as its /diagnostics key/values (`to_values`), the launcher and `lifecycle_manager`
read it back (`from_values`) instead of comparing strings to "True".
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

# the plant's true pose in its report (the launcher's progress line without a truth reader)
POSE_KEYS = ("north_m", "east_m", "yaw_rad")
LATENCY_KEYS = ("latency_p50_ms", "latency_p99_ms", "latency_max_ms")
TICK_KEYS = ("tick_late_p99_ms", "tick_late_max_ms")


@dataclass(frozen=True)
class PlantReport:
    mode: str = ""
    step: int = 0  # the sample in progress
    sim_time_s: float = 0.0
    deadline_misses: int = 0
    late_commands: int = 0
    bad_commands: int = 0
    lockstep_timeouts: int = 0
    saturated_steps: int = 0
    safe_state_steps: int = 0
    watchdog_events: int = 0
    watchdog_steps: int = 0
    injected_sensor_faults: int = 0
    catch_ups: int = 0
    caught_up_periods: int = 0
    clock_reanchors: int = 0
    inject_sensor_fault: str = "none"
    samples: int = 0  # commands whose latency was measured
    late_latencies: int = 0  # of them, over min(0.2 period, 5 ms) but not too late
    too_late_latencies: int = 0  # over min(period, 50 ms) (dp_plant/supervision.py)
    last_sample_answered: bool = False  # the command for the last sample came
    finished: bool = False  # after duration_s (or an implausible state): no more steps
    implausible: str = ""  # why the vessel's state left every plausible one ("": it did not)
    pose: tuple[float, float, float] | None = None  # the true pose [m, m, rad]
    latency_ms: dict[str, float] = field(default_factory=dict)  # LATENCY_KEYS, TICK_KEYS

    def to_values(self) -> dict[str, Any]:
        """The diagnostics key/values (str() of each value is what goes out)."""
        values: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "pose":
                if value is not None:
                    values.update({k: f"{v:.4f}" for k, v in zip(POSE_KEYS, value, strict=True)})
            elif f.name == "latency_ms":
                values.update({k: f"{v:.3f}" for k, v in value.items()})
            elif f.name == "implausible":
                if value:
                    values[f.name] = value
            else:
                values[f.name] = value
        return values

    @classmethod
    def from_values(cls, values: Mapping[str, str]) -> PlantReport:
        """The report from diagnostics key/values (a key missing or malformed: its default)."""
        kwargs: dict[str, Any] = {}
        for f in fields(cls):
            if f.name in values:
                parsed = _parse(values[f.name], f)
                if parsed is not None:
                    kwargs[f.name] = parsed
        pose = [_float(values.get(k)) for k in POSE_KEYS]
        if all(v is not None for v in pose):
            kwargs["pose"] = tuple(pose)
        latency = {k: _float(values.get(k)) for k in (*LATENCY_KEYS, *TICK_KEYS)}
        kwargs["latency_ms"] = {k: v for k, v in latency.items() if v is not None}
        return cls(**kwargs)


def _float(text: str | None) -> float | None:
    try:
        return None if text is None else float(text)
    except ValueError:
        return None


def _parse(text: str, f: dataclasses.Field[Any]) -> Any:
    kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
    if kind == "bool":
        return {"True": True, "False": False}.get(text)
    if kind == "int":
        try:
            return int(text)
        except ValueError:
            return None
    if kind == "float":
        return _float(text)
    if kind == "str":
        return text
    return None
