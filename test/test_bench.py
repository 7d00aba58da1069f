"""`dp-hil bench`'s bare chain: the graph's shape from the topic table, every step delivered."""

from __future__ import annotations

import pytest

from dp_hil.graph.bare_chain import ROLES, shape
from dp_hil.graph.bench import bare_chain
from dp_hil.ros.topics import CHAIN_TOPICS


def test_the_bare_chain_has_the_graphs_topics_and_hops() -> None:
    published = {t.name for role in ROLES for t in shape(role)[0]}
    assert published <= set(CHAIN_TOPICS) and "thrust/command" in published
    assert {t.name for t in shape("plant")[1]} == {"thrust/command"}
    assert {t.name for t in shape("controller")[1]} == {
        "state/pose",
        "state/twist",
        "disturbance/estimate",
    }
    assert "thrust/applied" in {t.name for t in shape("observer")[1]}  # eq 24: k serves k+1


@pytest.mark.graph
@pytest.mark.parametrize("executor", ["single", "events"])
def test_the_bare_chain_runs_every_step_with_each_executor(domain_id: int, executor: str) -> None:
    result = bare_chain(executor, 60, domain_id)
    assert result["steps"] == 60 and result["executor"] == executor
    assert (
        result["steps_per_s"] > 0 and 0 < result["round_trip_p50_ms"] <= result["round_trip_max_ms"]
    )
