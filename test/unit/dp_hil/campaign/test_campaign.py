"""Campaigns (dp_hil.campaign): the grid, the keys, the store and resume, failures, bad input; on a
real Dask cluster (in-process workers here, for speed; `dp-hil campaign` starts worker
processes)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from dp_hil.campaign.runner import run_campaign
from dp_hil.campaign.spec import load_campaign
from dp_hil.campaign.summary import groups, markdown, stats
from dp_hil.cli import main
from test.campaign_specs import TINY, write_spec
from test.paths import SCENARIOS
from test.processes import group_ends


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0"
    )
    with Client(cluster) as c:
        yield c
    cluster.close()


def test_the_grid_is_the_product_of_the_axes_with_stable_distinct_keys(tmp_path: Path) -> None:
    path = write_spec(tmp_path, TINY)
    campaign = load_campaign(path)
    assert len(campaign.cells) == 2 * 2 * 2 * 2
    assert len({c.key for c in campaign.cells}) == 16
    assert [c.key for c in load_campaign(path).cells] == [c.key for c in campaign.cells]
    narrow = next(c for c in campaign.cells if c.labels["thrust_limits_N"] == "narrow")
    assert narrow.params["plant"]["thrusters.max_thrust_N"] == [4.0, 4.0, 2.0]
    assert narrow.params["allocator"]["thrusters.max_thrust_N"] == [4.0, 4.0, 2.0]
    seeds = {c.labels["seed"]: c.params["plant"]["environment.seed"] for c in campaign.cells}
    assert seeds == {"1": 1, "2": 2}
    changed = load_campaign(write_spec(tmp_path, TINY.replace("0.5", "0.6"), "d.yaml"))
    assert not {c.key for c in changed.cells} & {c.key for c in campaign.cells}


def test_stored_cells_are_not_run_again_and_a_changed_cell_is(tmp_path: Path, client: Any) -> None:
    campaign = load_campaign(write_spec(tmp_path, TINY))
    out = tmp_path / "out"
    first = run_campaign(campaign, out, client=client, progress=None)
    assert len(first.computed) == 16 and not first.reused
    assert all(r["ok"] for r in first.stored.values())
    again = run_campaign(campaign, out, client=client, progress=None)
    assert not again.computed and len(again.reused) == 16
    assert again.stored == first.stored
    (out / "cells" / f"{campaign.cells[3].key}.json").unlink()  # as if interrupted before it
    resumed = run_campaign(campaign, out, client=client, progress=None)
    assert resumed.computed == [campaign.cells[3].key]
    summary = groups(campaign, resumed.stored)
    assert len(summary) == 8 and all(
        g["stats"]["position_rms_m"]["n"] == 2 for g in summary.values()
    )
    assert "± " in markdown(summary)


def test_a_cell_that_raises_is_recorded_failed_and_the_others_complete(
    tmp_path: Path, client: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    import dp_hil.sim.closed_loop as loop
    import dp_hil.sim.ensemble as ensemble

    real, real_batch = loop.simulate, ensemble.simulate_ensemble

    def bad(scn: Any) -> bool:
        return "seed" in scn.name and scn.plant.seed == 2 and "pid" in scn.name

    def flaky(scn: Any) -> Any:
        if bad(scn):
            raise RuntimeError("injected failure")
        return real(scn)

    def flaky_batch(members: Any) -> Any:  # the batch fails, then its cells run one by one
        if any(bad(m) for m in members):
            raise RuntimeError("injected failure")
        return real_batch(members)

    monkeypatch.setattr(loop, "simulate", flaky)
    monkeypatch.setattr(ensemble, "simulate_ensemble", flaky_batch)
    campaign = load_campaign(write_spec(tmp_path, TINY.replace("name: tiny", "name: seedy")))
    outcome = run_campaign(campaign, tmp_path / "out", client=client, progress=None)
    failed = [r for r in outcome.stored.values() if not r["ok"]]
    assert len(outcome.stored) == 16
    assert len(failed) == 4  # pid x seed 2 x 2 scenarios x 2 limit sets
    assert all(r["error"] == "RuntimeError: injected failure" for r in failed)
    record = json.loads((tmp_path / "out" / "cells" / f"{failed[0]['key']}.json").read_text())
    assert record["ok"] is False and "injected failure" in record["traceback"]


def test_batched_cells_equal_cells_run_one_by_one(tmp_path: Path, client: Any) -> None:
    campaign = load_campaign(write_spec(tmp_path, TINY))
    one = run_campaign(campaign, tmp_path / "one", client=client, progress=None, batch=1)
    batched = run_campaign(campaign, tmp_path / "all", client=client, progress=None)
    assert {r.get("batch") for r in batched.stored.values()} == {2}  # the two seeds together
    assert "batch" not in next(iter(one.stored.values()))
    for key, record in one.stored.items():
        other = batched.stored[key]["metrics"]
        for name, value in record["metrics"].items():
            if isinstance(value, float):
                assert other[name] == pytest.approx(value, rel=1e-12, abs=1e-12), name
    # made again from its record alone, each cell equals its stored metrics bit for bit: a
    # batched one in its batch (its mates' records beside it), a lone one alone
    from dp_hil.analysis.rerun import cell_again, load

    for out, stored in ((tmp_path / "one", one.stored), (tmp_path / "all", batched.stored)):
        for key, record in stored.items():
            art = load(out / "cells" / f"{key}.json")
            assert len(art.batch) == (2 if "batch" in record else 0)
            assert cell_again(art) == record["metrics"]


def test_interval_of_the_mean_is_students() -> None:
    s = stats([1.0, 2.0, 3.0])
    assert s["mean"] == 2.0 and s["std"] == 1.0
    assert s["ci95_high"] - s["mean"] == pytest.approx(4.303 / 3**0.5)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("name: x\naxis: {}\n", r"axis: unknown key; allowed: \['axes'"),
        ("name: x\naxes: {}\n", r"axes: the grid is empty"),
        ("name: x\naxes: {a: [1,\n", r"not valid YAML \(line 3: expected the node content"),
        ("name: x\naxes: {seed: [1]}\n", r"axes.scenario: required"),
        (f"axes: {{scenario: {{a: {SCENARIOS / 'paper.yaml'}}}, seed: []}}\n", r"axes.seed"),
        (
            f"axes: {{scenario: {{a: {SCENARIOS / 'paper.yaml'}}}, "
            "x: {b: {waves: {hs_m: 99}}}}\n",
            r"waves.hs_m must be in",
        ),
    ],
)
def test_a_bad_campaign_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, match: str
) -> None:
    import re

    assert main(["campaign", str(write_spec(tmp_path, text)), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(match, err), err


def test_a_scheduler_that_cannot_be_reached_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A port nobody listens on refuses at once: one line, no campaign header first, and no
    wait for the 10 s connect timeout."""
    import time

    path = write_spec(tmp_path, TINY)
    args = ["campaign", str(path), "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "10"]
    started = time.monotonic()
    assert main([*args, "--out", str(tmp_path / "o")]) == 2
    assert time.monotonic() - started < 2.0
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1 and "--scheduler tcp://127.0.0.1:9: cannot reach it" in err
    assert "Connection refused" in err and "campaign tiny" not in captured.out + err


def test_the_embedded_cluster_and_its_dashboard_listen_on_the_loopback_address_only() -> None:
    from dp_hil.campaign.runner import client_for, close_client

    client = client_for(None, 1)
    try:
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        assert client.dashboard_link.startswith("http://127.0.0.1:")
        workers = client.scheduler_info()["workers"]
        assert workers and all(w.startswith("tcp://127.0.0.1:") for w in workers)
    finally:
        close_client(client)


def test_sigint_stops_the_campaign_cleanly_and_the_same_command_resumes(tmp_path: Path) -> None:
    """As a background job (SIGINT ignored by the shell) or at a terminal (Ctrl-C reaches the
    whole process group, the workers too): interrupted, the campaign keeps its stored cells,
    closes its workers and says how to resume, without a worker's traceback."""
    import os
    import signal
    import subprocess
    import sys
    import time

    path = write_spec(tmp_path, TINY.replace("duration_s: 0.5", "duration_s: 6.0"))
    out = tmp_path / "o"
    cmd = [
        sys.executable,
        "-m",
        "dp_hil",
        "campaign",
        str(path),
        "--out",
        str(out),
        "--workers",
        "1",
    ]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),  # a background job
    )
    try:
        deadline = time.monotonic() + 60.0
        while not list(out.glob("cells/*.json")) and time.monotonic() < deadline:
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C at a terminal: the group
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "campaign interrupted" in err and "the same command resumes" in err
    assert "Traceback" not in err, err
    stored = len(list(out.glob("cells/*.json")))
    assert 1 <= stored < 16 and not list(out.glob("cells/*.tmp*"))
    # nothing of the run is left: its process group empties (workers and the resource
    # tracker leave within a second or two of the client)
    assert group_ends(proc.pid)
    campaign = load_campaign(path)
    resumed = run_campaign(campaign, out, workers=1, progress=None)
    assert len(resumed.reused) == stored and len(resumed.computed) == 16 - stored


def test_a_bad_batch_size_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(write_spec(tmp_path, TINY))
    assert main(["campaign", path, "--out", str(tmp_path / "o"), "--batch", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == ["dp-hil campaign: error: argument --batch: must be >= 1, got 0"]
    assert not (tmp_path / "o" / "cells").exists()
