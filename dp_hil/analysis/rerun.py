"""A result made again from its artefact alone (`dp-hil rerun`): a bag, a run folder or a
campaign cell holds the run's node parameters and its provenance (dp_hil/provenance.py); the
scenario is rebuilt from those parameters (not from today's scenario files), run again in
process (or through the graph), and compared signal by signal with what was recorded.

Same code and versions, lockstep or in process: every signal bit for bit. Otherwise each
signal's largest deviation (and when), and what changed (`provenance.differences`). A realtime
recording is compared within a tolerance, its deadline misses and late commands named: what a
lockstep rerun cannot reproduce.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from dp_hil.provenance import RUN_INFO, collect, differences
from dp_hil.ros.topics import THRUST_FEEDBACK
from dp_hil.scenario.scenario import Scenario, scenario_from_params
from dp_hil.sim.trajectory import Trajectory

REALTIME_TOLERANCE_M = 0.01  # a realtime recording against its lockstep rerun: position [m]
# the plant's counters that say why a realtime run is no lockstep run
TIMING_COUNTERS = ("deadline_misses", "late_commands", "catch_ups", "caught_up_periods")


@dataclass
class Artefact:
    """What a result's artefact holds: where it is, the run's parameters, provenance, mode, the
    recorded trajectory (None for a campaign cell: its metrics only) and metrics."""

    path: Path
    name: str
    mode: str
    params: dict[str, dict[str, Any]]
    provenance: dict[str, Any] | None
    trajectory: Trajectory | None = None
    metrics: dict[str, Any] | None = None
    timing: dict[str, int] = field(default_factory=dict)  # a realtime run's TIMING_COUNTERS
    # a bag without thrust/feedback has each thruster's applied thrust from thrust/applied
    # (B u) through pinv(B): the rerun's is read the same way to be compared
    applied_from_wrench: bool = False
    # a campaign cell computed in an ensemble batch: the batch's cells (name, params), in order,
    # and its place in it (the batch's numbers equal a lone run's to rounding only)
    batch: list[tuple[str, dict[str, dict[str, Any]]]] = field(default_factory=list)
    place: int = 0

    def scenario(self) -> Scenario:
        return scenario_from_params(self.name, self.params)


def load(path: Path) -> Artefact:
    """A bag (directory or .mcap), a run folder (its bag, or run_info.yaml with trajectory.npz)
    or a campaign cell's JSON; ValueError saying what is missing and what can still be done."""
    if not path.exists():
        raise ValueError(f"{path}: no such bag, run folder or campaign cell")
    if path.is_file() and path.suffix == ".json":
        return _cell(path)
    if path.is_dir() and (path / "bag").is_dir():
        return _bag(path / "bag")
    if path.is_dir() and (path / RUN_INFO).exists() and (path / "trajectory.npz").exists():
        return _folder(path)
    if path.suffix == ".mcap" or (path.is_dir() and any(path.glob("*.mcap"))):
        return _bag(path)
    if path.is_dir() and any(path.glob("*.db3")):
        return _bag(path)  # someone else's rosbag2 bag: read, then refused for what it lacks
    raise ValueError(
        f"{path}: neither a bag, a run folder (bag/, or {RUN_INFO} with trajectory.npz) nor a "
        "campaign cell (cells/<key>.json)"
    )


def _bag(bag: Path) -> Artefact:
    from dp_hil.analysis.runs import load_run

    run = load_run(bag)
    if not run.params or run.provenance is None:
        lacks = "no run parameters and " if not run.params else ""
        raise ValueError(
            f"{bag}: {lacks}no provenance (recorded before dp_hil kept one, or not by a dp_hil "
            f"graph): a rerun rebuilds the run from them; {_still(bag)}"
        )
    feedback = any(t.endswith("/" + THRUST_FEEDBACK) for t in run.counts)
    return Artefact(
        bag, run.name, run.mode, run.params, run.provenance, run.trajectory, None, _timing(bag),
        applied_from_wrench=not feedback,
    )  # fmt: skip


def _still(bag: Path) -> str:
    return f"`dp-hil analyze {bag}` and `dp-hil replay {bag}` still work"


def _folder(folder: Path) -> Artefact:
    info = yaml.safe_load((folder / RUN_INFO).read_text()) or {}
    if not isinstance(info, dict) or not info.get("parameters"):
        raise ValueError(f"{folder / RUN_INFO}: no run parameters in it")
    traj = Trajectory.load_npz(str(folder / "trajectory.npz"))
    return Artefact(
        folder, str(info.get("scenario", folder.name)), str(info.get("mode", "in_process")),
        info["parameters"], info.get("provenance"), traj,
    )  # fmt: skip


def _cell(path: Path) -> Artefact:
    record = json.loads(path.read_text())
    if not isinstance(record, dict) or "params" not in record or "provenance" not in record:
        raise ValueError(
            f"{path}: a campaign cell from before cells kept their parameters and provenance; "
            "`dp-hil campaign` computes it again when its key's code changed"
        )
    if not record.get("ok"):
        raise ValueError(f"{path}: the cell failed when it ran ({record.get('error')}): no result")
    art = Artefact(
        path, str(record.get("name", path.stem)), "in_process", record["params"],
        record["provenance"], None, record.get("metrics"),
    )  # fmt: skip
    keys = record.get("batch_keys") or []
    mates = [path.with_name(f"{k}.json") for k in keys]
    if keys and all(m.exists() for m in mates):
        records = [json.loads(m.read_text()) for m in mates]
        if all("params" in r for r in records):
            art.batch = [(str(r["name"]), r["params"]) for r in records]
            art.place = keys.index(record.get("key"))
    return art


def cell_again(art: Artefact) -> dict[str, Any]:
    """A campaign cell's metrics computed again as they were: in its ensemble batch (its mates'
    records beside it), else alone."""
    from dp_hil.campaign.cell import run_batch, run_cell

    if art.batch:
        result = run_batch(art.batch)[art.place]
    else:
        result = run_cell(art.name, art.params)
    if not result.get("ok"):
        raise ValueError(f"{art.path}: the cell fails when made again: {result.get('error')}")
    return dict(result["metrics"])


def _timing(bag: Path) -> dict[str, int]:
    """The plant's last report of its timing counters in the bag (/diagnostics)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    from dp_hil.bag.bagfile import read_bag

    last: dict[str, int] = {}
    for m in read_bag(bag).messages:
        if m.topic != "/diagnostics":
            continue
        for status in deserialize_message(m.data, DiagnosticArray).status:
            values = {kv.key: kv.value for kv in status.values}
            if "deadline_misses" in values:
                last = {k: int(values[k]) for k in TIMING_COUNTERS if k in values}
    return last


@dataclass
class Signal:
    name: str
    unit: str
    deviation: float  # the largest |recorded - rerun| (inf: the sample counts differ)
    at_s: float | None  # when


def as_recorded(art: Artefact, again: Trajectory, scn: Scenario) -> Trajectory:
    """The rerun's trajectory as the artefact holds it: a bag without thrust/feedback has the
    applied thrusts read back from the wrench, at the commanded angles (dp_hil/bag/samples.py)."""
    if not art.applied_from_wrench:
        return again
    u = again.tau_applied @ np.linalg.pinv(scn.plant.config.B).T
    return replace(again, u_applied=u.reshape(again.u_applied.shape), angle_applied=again.angle_cmd)


def compare(recorded: Trajectory, again: Trajectory) -> list[Signal]:
    """Every signal both hold, by name: its largest deviation and its time (NaN where both are
    NaN counts as equal: a component off in both)."""
    a_cols, b_cols = recorded.columns(), again.columns()
    out = []
    for name, (unit, a) in a_cols.items():
        if name == "t" or name not in b_cols:
            continue
        b = b_cols[name][1]
        if a.shape != b.shape:
            out.append(Signal(name, unit, math.inf, None))
            continue
        if np.all(np.isnan(a)) or a.size == 0:
            continue  # not recorded (e.g. the estimate of a run without one)
        diff = np.where(np.isnan(a) & np.isnan(b), 0.0, np.abs(a - b))
        diff = np.where(np.isnan(diff), math.inf, diff)
        k = int(np.argmax(diff))
        worst = float(diff[k])
        t = recorded.t[k] if k < recorded.t.size else None
        out.append(Signal(name, unit, worst, float(t) if t is not None and worst else None))
    return out


def off_periods(recorded: Trajectory, again: Trajectory, share: float = 0.01) -> list[float]:
    """The periods whose applied wrench differs from the rerun's by more than `share` of its
    largest magnitude, by their start time: in a realtime recording against its lockstep
    rerun, where a late command was held (a deadline miss) and the two timelines part."""
    a, b = recorded.tau_applied, again.tau_applied
    if a.shape != b.shape or a.size == 0:
        return []
    scale = np.nanmax(np.abs(b), axis=0)
    scale = np.where(scale > 0.0, scale, 1.0)
    off = np.nanmax(np.abs(a - b) / scale, axis=1) > share
    return [float(recorded.t[k]) for k in np.flatnonzero(off)]


def compare_metrics(stored: Mapping[str, Any], again: Mapping[str, Any]) -> list[Signal]:
    """A campaign cell's stored metrics against the rerun's, every number by name."""
    out = []
    for key, value in stored.items():
        other = again.get(key)
        if isinstance(value, int | float) and isinstance(other, int | float):
            same = value == other or (math.isnan(value) and math.isnan(other))
            out.append(Signal(key, "", 0.0 if same else abs(float(value) - float(other)), None))
    return out


def differences_now(recorded: Mapping[str, Any] | None, mode: str) -> list[str]:
    """What differs between the artefact's provenance and this process's, running in mode."""
    if recorded is None:
        return ["the artefact has no provenance"]
    return differences(recorded, collect(mode))


def tune_trial(path: Path, number: int | None) -> tuple[str, list[Signal]]:
    """A tuning trial (default the knee) made again from the study's front.json alone: its
    candidate on the study's seas and seeds, each objective against the stored value."""
    from dp_hil.campaign.tune import Tuning, in_process

    front_json = path / "front.json" if path.is_dir() else path
    data = json.loads(front_json.read_text())
    if "tuning" not in data:
        raise ValueError(f"{front_json}: a study from before front.json kept what it searched")
    spec = data["tuning"]
    tuning = Tuning(
        spec["seas"], spec["law"], tuple(spec["objectives"]), tuple(spec["seeds"]),
        tuple(spec["held_out"]), tuple(spec["gains"]),
        {k: (float(v[0]), float(v[1])) for k, v in spec["ranges"].items()},
        float(spec["min_damping"]),
    )  # fmt: skip
    which = data["knee"]["number"] if number is None else number
    found = [t for t in data["trials"] if t["number"] == which]
    if not found or found[0]["values"] is None:
        raise ValueError(f"{front_json}: no simulated trial {which}")
    trial = found[0]
    [results] = in_process([tuning.cells(trial["params"], tuning.seeds)])
    bad = [r["error"] for r in results if not r.get("ok")]
    if bad:
        raise ValueError(f"trial {which} failed when made again: {bad[0]}")
    again = tuning.objectives_of([r["metrics"] for r in results])
    signals = [
        Signal(name, "", abs(float(a) - float(b)) if a != b else 0.0, None)
        for name, a, b in zip(tuning.objectives, trial["values"], again, strict=True)
    ]
    return f"trial {which} of {front_json}", signals
