"""The vessel library (config/vessels/*.yaml): a vessel's M and D, its thrusters with their
kinds, limits and rates, its wind and wave-drift data and its scale, each file citing its
source. A scenario names one (`vessel: csad`) or a file of the same form (`vessel: my.yaml`).

A thruster item: name, type (fixed | tunnel | azimuth), x, y [m]; optional angle_deg (a fixed
thruster's line, an azimuth's start), max_thrust_N (ahead), max_astern_N (default: as ahead;
0: ahead only), time_constant_s, rate_limit_N_s; for an azimuth angle_range_deg [min, max]
(default: free), slew_deg_s, forbidden_deg [[from, to], ...] (clockwise from `from`).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from dp_common.thrusters import Kind, Thruster, configuration_rank
from dp_common.vessel import VesselModel

VESSEL_KEYS = ("name", "description", "source", "scale", "M", "D", "thrusters", "wind", "waves")
REQUIRED = ("name", "source", "M", "D", "thrusters")
THRUSTER_KEYS = (
    "name", "type", "x", "y", "angle_deg", "max_thrust_N", "max_astern_N", "time_constant_s",
    "rate_limit_N_s", "angle_range_deg", "slew_deg_s", "forbidden_deg",
)  # fmt: skip
# the plant's wind and wave-drift parameters a vessel file may set (after "wind." / "waves.")
WIND_KEYS = ("c_x", "c_y", "c_n", "frontal_area_m2", "lateral_area_m2", "length_m")
WAVE_KEYS = ("drift_c_x", "drift_c_y", "drift_c_n", "length_m", "beam_m")
SUFFIX = ".yaml"


@dataclass(frozen=True, eq=False)
class VesselSpec:
    """One vessel of the library (or a file like them)."""

    name: str
    description: str
    source: str
    scale: float  # Froude scale 1:scale (1: full scale)
    model: VesselModel
    thrusters: tuple[Thruster, ...]
    wind: dict[str, float]
    waves: dict[str, float]
    path: Path


def library_dir() -> Path:
    """config/vessels of the source tree, else of the installed package's share directory
    (a pip install's prefix, or a colcon install on AMENT_PREFIX_PATH)."""
    here = Path(__file__).resolve().parents[2] / "config" / "vessels"
    prefixes = [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]
    candidates = [
        here,
        *(Path(p) / "share" / "dp_hil" / "config" / "vessels" for p in prefixes if p),
    ]
    return next((c for c in candidates if c.is_dir()), here)


def library() -> dict[str, Path]:
    """The library's vessels by name (the file's stem)."""
    return {p.stem: p for p in sorted(library_dir().glob(f"*{SUFFIX}"))}


def resolve(name_or_path: str | Path, relative_to: Path | None = None) -> Path:
    """A library name (csad) or a path to a vessel file (relative to the scenario's folder)."""
    text = str(name_or_path)
    known = library()
    if text in known:
        return known[text]
    path = Path(text)
    if not path.is_absolute() and relative_to is not None:
        path = relative_to / path
    if path.suffix != SUFFIX or not path.is_file():
        raise ValueError(
            f"vessel {text!r}: neither a vessel of the library ({', '.join(known)}) nor a "
            f"vessel file (*{SUFFIX})"
        )
    return path


def load_vessel(name_or_path: str | Path, relative_to: Path | None = None) -> VesselSpec:
    """Read and check a vessel; every error names the file and the key."""
    path = resolve(name_or_path, relative_to)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({exc})") from exc
    try:
        return _vessel(data, path)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc


def _vessel(data: Any, path: Path) -> VesselSpec:
    if not isinstance(data, Mapping):
        raise ValueError(f"expected a mapping of {list(VESSEL_KEYS)}, got {data!r}")
    _known(data, VESSEL_KEYS, "")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise ValueError(f"missing keys {missing}")
    scale = _number(data.get("scale", 1.0), "scale")
    if not scale >= 1.0:
        raise ValueError(f"scale: the Froude scale 1:scale is >= 1 (1: full scale), got {scale!r}")
    items = data["thrusters"]
    if not isinstance(items, list) or not items:
        raise ValueError("thrusters: expected a non-empty list of {name, type, x, y, ...}")
    thrusters = tuple(_thruster(item, i) for i, item in enumerate(items))
    names = [t.name for t in thrusters]
    if len(set(names)) != len(names):
        raise ValueError(f"thrusters: names must be unique, got {names}")
    rank = configuration_rank(thrusters)
    if rank < 3:
        raise ValueError(
            f"thrusters: the thrust configuration has rank {rank} < 3: {names} cannot give "
            "surge, sway and yaw independently (a layout without a sway force or a yaw moment)"
        )
    if any(t.rotates for t in thrusters):
        unlimited = [t.name for t in thrusters if not math.isfinite(t.max_thrust_N)]
        if unlimited:
            raise ValueError(
                f"thrusters {unlimited}: max_thrust_N is needed: a layout with azimuths is "
                "allocated by a QP over every thruster's limits"
            )
    try:
        model = VesselModel(data["M"], data["D"])
    except ValueError as exc:
        raise ValueError(f"M, D: {exc}") from exc
    return VesselSpec(
        str(data["name"]),
        str(data.get("description", "")),
        str(data["source"]),
        scale,
        model,
        thrusters,
        _numbers(data.get("wind", {}), WIND_KEYS, "wind"),
        _numbers(data.get("waves", {}), WAVE_KEYS, "waves"),
        path,
    )


def _thruster(item: Any, i: int) -> Thruster:
    where = f"thrusters[{i}]"
    if not isinstance(item, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {item!r}")
    _known(item, THRUSTER_KEYS, f"{where}.")
    missing = [k for k in ("name", "type", "x", "y") if k not in item]
    if missing:
        raise ValueError(f"{where}: missing keys {missing}")
    where = f"{where} ({item['name']})"
    kind = str(item["type"])
    if kind not in set(Kind):
        raise ValueError(f"{where}.type: one of {[str(k) for k in Kind]}, got {kind!r}")
    number = {k: _number(item[k], f"{where}.{k}") for k in THRUSTER_KEYS if k in item and k not in (
        "name", "type", "angle_range_deg", "forbidden_deg")}  # fmt: skip
    angle_range = item.get("angle_range_deg")
    forbidden = _list(item.get("forbidden_deg", []), f"{where}.forbidden_deg")
    sectors = tuple(_pair(s, f"{where}.forbidden_deg[{j}]") for j, s in enumerate(forbidden))
    try:
        return Thruster(
            str(item["name"]),
            number["x"],
            number["y"],
            kind,
            number.get("max_thrust_N", math.inf),
            math.radians(number["angle_deg"]) if "angle_deg" in number else None,
            number.get("max_astern_N"),
            _pair(angle_range, f"{where}.angle_range_deg") if angle_range is not None else None,
            math.radians(number["slew_deg_s"]) if "slew_deg_s" in number else math.inf,
            sectors,
            number.get("time_constant_s", 0.0),
            number.get("rate_limit_N_s", math.inf),
        )
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from exc


def _known(data: Mapping[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
    for key in data:
        if key not in allowed:
            raise ValueError(f"{prefix}{key}: unknown key; allowed: {sorted(allowed)}")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{where}: expected a number, got {value!r}")
    return float(value)


def _numbers(section: Any, allowed: tuple[str, ...], where: str) -> dict[str, float]:
    if not isinstance(section, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {section!r}")
    _known(section, allowed, f"{where}.")
    return {k: _number(v, f"{where}.{k}") for k, v in section.items()}


def _list(value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise ValueError(f"{where}: expected a list of [from, to] pairs, got {value!r}")
    return value


def _pair(value: Any, where: str) -> tuple[float, float]:
    """Two angles in degrees -> radians."""
    if not isinstance(value, list) or len(value) != 2:
        raise ValueError(f"{where}: expected [from, to] in degrees, got {value!r}")
    low, high = (_number(v, where) for v in value)
    return math.radians(low), math.radians(high)
