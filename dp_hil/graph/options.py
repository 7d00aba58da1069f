"""How a graph run is to be run: one frozen, validated, picklable record (the launcher's options,
and what the control side's launcher of a split run receives from the parent process)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from enum import StrEnum
from pathlib import Path
from typing import Any

from dp_common.choices import Executor, LifecycleFrom, Mode
from dp_hil.graph.lifecycle_policy import OnDeparture
from dp_hil.graph.link import LinkSpec
from dp_hil.graph.policies import OnDiskFull, OnNodeExit, SensorInput, SensorQos, Split

MAX_DOMAIN_ID = 232  # Fast DDS's port mapping allows 0..232
_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_namespace(namespace: str) -> None:
    """A ValueError naming what is wrong with a ROS namespace (/cs2, /fleet/vessel_1)."""
    tokens = namespace.strip("/").split("/") if namespace.strip("/") else []
    bad = [t for t in tokens if not _NAME_TOKEN.fullmatch(t)]
    if not tokens:
        raise ValueError(f"namespace {namespace!r}: the graph needs one below / (e.g. /cs2)")
    if bad or "//" in namespace:
        raise ValueError(
            f"namespace {namespace!r} is not a ROS namespace: tokens of letters, digits and _ "
            f"that do not start with a digit, separated by / (e.g. /cs2)"
            + (f"; not valid: {bad}" if bad else "")
        )


@dataclass(frozen=True)
class RunOptions:
    """A graph run's options (dp_hil.graph.launcher.run_graph says what each does). A choice
    may be given as its string; every field is checked, and an error names it."""

    mode: Mode = Mode.LOCKSTEP
    out_dir: Path | None = None  # None: runs/<scenario>-<mode>-<time>/
    domain_id: int | None = None  # None: $ROS_DOMAIN_ID, else 0
    namespace: str = "/cs2"
    connect_timeout_s: float = 30.0
    stall_timeout_s: float = 20.0
    param_overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    rt_priority: int = 0  # realtime: SCHED_FIFO priority of the loop nodes (0: normal)
    record: bool = True
    on_node_exit: OnNodeExit = OnNodeExit.RESPAWN
    on_disk_full: OnDiskFull = OnDiskFull.STOP
    executor: Executor | None = None  # None: $DP_HIL_EXECUTOR, else events
    split: Split | None = None
    link: LinkSpec | None = None  # with split: delay, jitter, loss of the link
    sensor_qos: SensorQos = SensorQos.RELIABLE
    foxglove_port: int | None = None
    consequence_hz: float | None = None  # also run the consequence analysis at this rate
    nmea: tuple[str, int] | None = None  # also send the sensors as NMEA 0183 to (host, port)
    sensor_input: SensorInput = SensorInput.NATIVE  # the control side reads the sensors from
    commands_udp: bool = False  # the commands go to the plant as UDP datagrams (a DP computer)
    lifecycle_from: LifecycleFrom = LifecycleFrom.ANY
    on_lifecycle_departure: OnDeparture = OnDeparture.RESTORE
    secure: Path | None = None  # a DDS-Security keystore (made there if missing)

    def __post_init__(self) -> None:
        for f in fields(self):
            kind = _choice_of(f.type)
            value = getattr(self, f.name)
            if kind is not None and value is not None and not isinstance(value, kind):
                if value not in set(kind):
                    raise ValueError(
                        f"{f.name} must be one of {[str(c) for c in kind]}, got {value!r}"
                    )
                object.__setattr__(self, f.name, kind(value))
        ns = self.namespace if self.namespace.startswith("/") else "/" + self.namespace
        check_namespace(ns)
        object.__setattr__(self, "namespace", ns)
        if self.out_dir is not None:
            object.__setattr__(self, "out_dir", Path(self.out_dir))
        if self.secure is not None:
            object.__setattr__(self, "secure", Path(self.secure))
        if self.domain_id is not None and not 0 <= self.domain_id <= MAX_DOMAIN_ID:
            raise ValueError(f"domain_id must be 0-{MAX_DOMAIN_ID}, got {self.domain_id}")
        if self.consequence_hz is not None and not 0.0 < self.consequence_hz <= 10.0:
            raise ValueError(f"consequence rate must be in (0, 10] Hz, got {self.consequence_hz}")
        if self.nmea is not None and not 1 <= self.nmea[1] <= 65533:
            raise ValueError(f"NMEA port must be 1-65533, got {self.nmea[1]}")
        if self.foxglove_port is not None and not 0 <= self.foxglove_port <= 65535:
            raise ValueError(f"foxglove port must be 0-65535, got {self.foxglove_port}")
        if (self.sensor_input != SensorInput.NATIVE or self.commands_udp) and self.split:
            raise ValueError(
                "sensor_input nmea/navsat and commands_udp run on one host only (their UDP "
                "goes to the loopback address); use --split without them"
            )
        if self.link is not None and self.split is None:
            raise ValueError("a link setting needs split='netns' (--split netns)")
        for name in ("connect_timeout_s", "stall_timeout_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")

    @property
    def lockstep(self) -> bool:
        return self.mode == Mode.LOCKSTEP

    def overrides_for(self, node: str) -> dict[str, Any]:
        return dict(self.param_overrides.get(node, {}))


_CHOICES = {
    c.__name__: c
    for c in (
        Mode,
        Executor,
        LifecycleFrom,
        OnDeparture,
        OnDiskFull,
        OnNodeExit,
        SensorInput,
        SensorQos,
        Split,
    )
}


def _choice_of(annotation: Any) -> type[StrEnum] | None:
    """The StrEnum a field's annotation names ("Mode", "Split | None"), if any."""
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", "")
    return _CHOICES.get(text.split("|")[0].strip())
