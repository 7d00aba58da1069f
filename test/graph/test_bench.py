"""`dp-hil bench`'s bare chain as real processes: every step delivered with each executor."""

from __future__ import annotations

import pytest

from dp_hil.graph.bench import bare_chain


@pytest.mark.graph
@pytest.mark.parametrize("executor", ["single", "events"])
def test_the_bare_chain_runs_every_step_with_each_executor(domain_id: int, executor: str) -> None:
    result = bare_chain(executor, 60, domain_id)
    assert result["steps"] == 60 and result["executor"] == executor
    assert (
        result["steps_per_s"] > 0 and 0 < result["round_trip_p50_ms"] <= result["round_trip_max_ms"]
    )
