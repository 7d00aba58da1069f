"""A graph run's options: choices from their strings, each field checked with its name, and the
record picklable (the split run's control side receives it)."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from dp_common.choices import Mode
from dp_hil.graph.link import LinkSpec
from dp_hil.graph.options import RunOptions
from dp_hil.graph.policies import OnDiskFull, OnNodeExit, SensorQos, Split


def test_choices_given_as_strings_become_their_enums_and_the_record_pickles() -> None:
    opts = RunOptions(
        mode="realtime",  # type: ignore[arg-type]
        on_node_exit="continue",  # type: ignore[arg-type]
        on_disk_full="continue",  # type: ignore[arg-type]
        sensor_qos="best_effort",  # type: ignore[arg-type]
        split="netns",  # type: ignore[arg-type]
        link=LinkSpec.parse("delay=10,jitter=1,loss=1%"),
        namespace="fleet/v1",
        out_dir="runs/x",  # type: ignore[arg-type]
        param_overrides={"plant": {"substeps": 8}},
    )
    assert opts.mode is Mode.REALTIME and not opts.lockstep
    assert opts.on_node_exit is OnNodeExit.CONTINUE and opts.on_disk_full is OnDiskFull.CONTINUE
    assert opts.sensor_qos is SensorQos.BEST_EFFORT and opts.split is Split.NETNS
    assert opts.namespace == "/fleet/v1" and opts.out_dir == Path("runs/x")
    assert opts.overrides_for("plant") == {"substeps": 8} and opts.overrides_for("observer") == {}
    assert pickle.loads(pickle.dumps(opts)) == opts


@pytest.mark.parametrize(
    ("fields", "says"),
    [
        ({"mode": "fast"}, r"mode must be one of \['lockstep', 'realtime'\], got 'fast'"),
        ({"on_node_exit": "retry"}, r"on_node_exit must be one of"),
        ({"namespace": "/1cs2"}, r"not a ROS namespace"),
        ({"namespace": "/"}, r"needs one below /"),
        ({"link": LinkSpec.parse("delay=5")}, r"needs split='netns'"),
        ({"foxglove_port": 70000}, r"foxglove port must be 0-65535"),
        ({"domain_id": 300}, r"domain_id must be 0-232"),
        ({"stall_timeout_s": 0}, r"stall_timeout_s must be > 0"),
    ],
)
def test_a_bad_option_is_refused_naming_the_field(fields: dict[str, object], says: str) -> None:
    with pytest.raises(ValueError, match=says):
        RunOptions(**fields)  # type: ignore[arg-type]
