"""A campaign file -> its cells: every combination of the axes, each a resolved scenario.

    name: baseline
    duration_s: 60                        # optional: every cell's run length
    overrides: {plant: {substeps: 4}}     # optional: scenario keys set in every cell
    axes:                                 # the grid: the product of every axis
      scenario: {calm: config/scenarios/sea_calm.yaml, ...}    # label -> scenario file
      controller: {pid: {control_law: pid, observer: none}}   # label -> scenario keys
      thrust_limits_N: {unlimited: [.inf, .inf, .inf], paper_saturated: [4, 4, 2]}
      seed: [1, 2, 3]                     # environment.seed (and the sensors' noise)

`scenario` is required (files relative to the campaign file, else to the working directory);
`thrust_limits_N` sets the vessel's physical limits and the allocator's planned ones alike;
`seed` lists seeds; any other axis maps labels to scenario keys, merged like `overrides`.
A cell's key is the SHA-256 of its fully resolved node parameters and of the code version (the
source of the cores, the loop and the metrics), so a stored result is reused exactly when
neither changed.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dp_hil.provenance import source_hash
from dp_hil.scenario.scenario import (
    merged,
    read_scenario_data,
    read_yaml_mapping,
    scenario_from_dict,
)

RESERVED_AXES = ("scenario", "thrust_limits_N", "seed")
_TOP_KEYS = ("name", "description", "duration_s", "overrides", "axes")


@dataclass(frozen=True)
class Cell:
    """One point of the grid: its labels per axis, the scenario data, the resolved node
    parameters and the key of its result."""

    labels: dict[str, str]
    data: dict[str, Any]
    params: dict[str, dict[str, Any]]
    key: str

    @property
    def group(self) -> str:
        """The labels except the seed: the cells whose results are pooled."""
        return ", ".join(f"{a}={v}" for a, v in self.labels.items() if a != "seed")

    @property
    def label(self) -> str:
        return ", ".join(f"{a}={v}" for a, v in self.labels.items())


@dataclass(frozen=True)
class Campaign:
    name: str
    path: Path
    axes: dict[str, list[str]]
    cells: list[Cell]


def code_version() -> str:
    """SHA-256 of the source a cell's numbers come from (dp_hil/provenance.py)."""
    return source_hash()


def _json_safe(value: Any) -> Any:
    """Parameter values as canonical JSON (inf and NaN spelled out)."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in sorted(value.items())}
    return value


def cell_key(params: Mapping[str, Mapping[str, Any]], version: str) -> str:
    text = json.dumps({"params": _json_safe(dict(params)), "code": version}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _mapping(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping) or not value:
        raise ValueError(f"{where}: expected a non-empty mapping of label -> value, got {value!r}")
    return value


def with_thrust_limits(data: dict[str, Any], limits: Any, where: str) -> dict[str, Any]:
    """The scenario data with its vessel's thrusters limited to these [N], and the allocator's
    planned limits alike; ValueError naming `where` when they do not fit its thrusters."""
    if not isinstance(limits, list) or not all(isinstance(v, int | float) for v in limits):
        raise ValueError(f"{where}: expected a list of thrust limits [N], got {limits!r}")
    thrusters = (data.get("vessel") or {}).get("thrusters")
    if not isinstance(thrusters, list) or len(thrusters) != len(limits):
        n = len(thrusters) if isinstance(thrusters, list) else 0
        raise ValueError(f"{where}: {len(limits)} limits for the scenario's {n} vessel.thrusters")
    vessel = dict(data["vessel"])
    vessel["thrusters"] = [
        {**t, "max_thrust_N": float(v)} for t, v in zip(thrusters, limits, strict=True)
    ]
    allocation = {**(data.get("allocation") or {}), "thrust_limits_N": [float(v) for v in limits]}
    return {**data, "vessel": vessel, "allocation": allocation}


def load_campaign(path: str | Path) -> Campaign:
    """Read and expand a campaign file; errors name the file and the key."""
    p = Path(path)
    spec = read_yaml_mapping(p, "campaign")
    try:
        return _expand(spec, p)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from exc


def _expand(spec: Any, path: Path) -> Campaign:
    if not isinstance(spec, Mapping):
        raise ValueError("a campaign must be a mapping with axes")
    for key in spec:
        if key not in _TOP_KEYS:
            raise ValueError(f"{key}: unknown key; allowed: {sorted(_TOP_KEYS)}")
    axes = spec.get("axes")
    if not isinstance(axes, Mapping) or not axes:
        raise ValueError("axes: the grid is empty (give at least a scenario axis)")
    if "scenario" not in axes:
        raise ValueError("axes.scenario: required (label -> scenario file)")
    overrides = spec.get("overrides") or {}
    if not isinstance(overrides, Mapping):
        raise ValueError(f"overrides: expected a mapping, got {overrides!r}")
    choices: dict[str, list[tuple[str, Any]]] = {}
    for axis, values in axes.items():
        if axis == "seed":
            if not isinstance(values, list) or not values:
                raise ValueError(f"axes.seed: expected a non-empty list of seeds, got {values!r}")
            if not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in values):
                raise ValueError(f"axes.seed: seeds are integers >= 0, got {values!r}")
            choices[axis] = [(str(s), s) for s in values]
        else:
            choices[axis] = [(str(k), v) for k, v in _mapping(values, f"axes.{axis}").items()]
    base_dir = path.parent
    scenarios: dict[str, dict[str, Any]] = {}
    for label, file in choices["scenario"]:
        candidate = Path(str(file))
        if not candidate.is_absolute() and (base_dir / candidate).exists():
            candidate = base_dir / candidate
        try:
            scenarios[label] = read_scenario_data(candidate)
        except ValueError as exc:
            raise ValueError(f"axes.scenario.{label}: {exc}") from exc
    version = code_version()
    names = list(choices)
    cells = []
    for combo in itertools.product(*(choices[a] for a in names)):
        labels = {a: label for a, (label, _) in zip(names, combo, strict=True)}
        picked = {a: value for a, (_, value) in zip(names, combo, strict=True)}
        data = dict(scenarios[labels["scenario"]])
        data = merged(data, overrides)
        if "duration_s" in spec:
            data["duration_s"] = spec["duration_s"]
        for axis in names:
            where = f"axes.{axis}.{labels[axis]}"
            if axis == "thrust_limits_N":
                data = with_thrust_limits(data, picked[axis], where)
            elif axis == "seed":
                data = merged(data, {"environment": {"seed": picked[axis]}})
            elif axis != "scenario":
                if not isinstance(picked[axis], Mapping):
                    raise ValueError(f"{where}: expected scenario keys, got {picked[axis]!r}")
                data = merged(data, picked[axis])
        data["name"] = f"{spec.get('name', path.stem)}[{', '.join(labels.values())}]"
        try:
            scn = scenario_from_dict(data)
        except ValueError as exc:
            raise ValueError(f"cell {labels}: {exc}") from exc
        cells.append(Cell(labels, data, scn.params, cell_key(scn.params, version)))
    return Campaign(
        str(spec.get("name", path.stem)),
        path,
        {a: [c for c, _ in v] for a, v in choices.items()},
        cells,
    )
