"""The recorder node's parameter contract (ROS-free)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from dp_common.params import ChainInputs, NodeContract, ParamSpec
from dp_common.validation import positive

LOG_TIMES = ("receive", "stamp")


@dataclass(frozen=True)
class RecorderSettings(ChainInputs):
    """The recorder reads no chain input: no stamp window (it records what comes)."""

    output: str
    topics: tuple[str, ...]  # empty: every topic of the namespace, plus /clock, /diagnostics
    flush_period_s: float
    run_info: str  # YAML describing the run, stored in the bag (MCAP metadata "dp_hil")
    reserve_mb: float = 4.0  # room kept to close the bag on a full disk
    min_free_mb: float = 16.0  # the bag is closed when the disk has less free
    log_time: str = "receive"  # a message's log time: when received, or its sample stamp


def build(v: Mapping[str, Any]) -> RecorderSettings:
    if not str(v["output"]):
        raise ValueError("output must name the bag directory to write")
    return RecorderSettings(
        output=str(v["output"]),
        topics=tuple(str(t) for t in v["topics"] if str(t)),
        flush_period_s=positive("flush_period_s", v["flush_period_s"]),
        run_info=str(v["run_info"]),
        reserve_mb=float(v["reserve_mb"]),
        min_free_mb=float(v["min_free_mb"]),
        log_time=str(v["log_time"]),
        input_stamp_window_s=0.0,
    )


RECORDER = NodeContract(
    "recorder",
    (
        ParamSpec("output", "", "bag directory to create (rosbag2 layout: metadata.yaml + .mcap)"),
        ParamSpec(
            "topics",
            [""],
            "topics to record; [''] = the namespace + /clock, /diagnostics. Activation waits "
            "until every listed topic is subscribed",
        ),
        ParamSpec(
            "flush_period_s",
            0.5,
            "close the MCAP chunk and flush at least this often [s]",
            True,
            0.01,
            60.0,
        ),
        ParamSpec("run_info", "", "YAML description of the run, stored in the bag"),
        ParamSpec(
            "reserve_mb",
            4.0,
            "room [MiB] taken when the bag is opened and given back to close it (summary, "
            "metadata) when the disk is full",
            True,
            0.0,
            1024.0,
        ),
        ParamSpec(
            "min_free_mb",
            16.0,
            "the bag is closed (valid, indexed) when the disk has less free than this [MiB]; "
            "the recorder then reports ERROR and records nothing more; 0: only a failed write",
            True,
            0.0,
            1e6,
        ),
        ParamSpec(
            "log_time",
            "receive",
            "each message's log time in the bag: receive (the DDS receive time, wall clock) or "
            "stamp (the sample's stamp in its header, the clock's time for others: sim time in "
            "lockstep, so the bag's timeline matches its data); publish time stays the source time",
            choices=LOG_TIMES,
        ),
    ),
    build,
)
