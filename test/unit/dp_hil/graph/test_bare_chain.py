"""`dp-hil bench`'s bare chain (dp_hil.graph.bare_chain): the graph's shape from the topic table."""

from __future__ import annotations

from dp_hil.graph.bare_chain import ROLES, shape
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
