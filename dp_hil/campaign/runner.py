"""Run a campaign's cells on Dask: an embedded LocalCluster sized to the machine, or an existing
scheduler; results stored per cell under <out>/cells/<key>.json as each one finishes, so an
interrupted campaign resumes with the missing cells only.

The client stores (workers only compute), one file per key, written to a temporary name and
renamed: a killed client leaves whole files or none. A worker lost mid-cell has its cell
rescheduled by Dask; a stored cell is never submitted again.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import socket
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from dp_hil.campaign.cell import run_batch, run_cell
from dp_hil.campaign.spec import Campaign, Cell
from dp_hil.progress import Progress


@dataclass
class Outcome:
    stored: dict[str, dict[str, Any]] = field(default_factory=dict)  # key -> record
    computed: list[str] = field(default_factory=list)  # keys run by this call
    reused: list[str] = field(default_factory=list)  # keys found in the store
    wall_s: float = 0.0


def cell_path(out: Path, key: str) -> Path:
    return out / "cells" / f"{key}.json"


def load_stored(out: Path, cell: Cell) -> dict[str, Any] | None:
    path = cell_path(out, cell.key)
    if not path.exists():
        return None
    try:
        record: dict[str, Any] = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None  # not a whole record: computed again
    return record


def store(out: Path, cell: Cell, result: dict[str, Any]) -> dict[str, Any]:
    record = {
        "key": cell.key, "labels": cell.labels, "name": cell.data["name"], **result,
        "params": cell.params,  # what the cell ran on: enough to run it again by itself
    }  # fmt: skip
    path = cell_path(out, cell.key)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    tmp.replace(path)
    return record


LOOPBACK = "127.0.0.1"
DEFAULT_DASHBOARD = f"{LOOPBACK}:0"  # the embedded cluster's dashboard: loopback, any free port


def client_for(
    scheduler: str | None,
    workers: int | None,
    timeout_s: float = 10.0,
    dashboard: str | None = DEFAULT_DASHBOARD,
) -> Any:
    """A Dask client: on `scheduler` (tcp://host:port), else on an embedded LocalCluster of
    `workers` single-threaded processes (default: one per core) listening on the loopback
    address only, its dashboard on `dashboard` (HOST:PORT; None: no dashboard). A scheduler
    that refuses the connection is an error at once (Dask would retry until timeout_s)."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        _reachable(scheduler, timeout_s)
        try:
            return Client(scheduler, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ValueError(f"--scheduler {scheduler}: cannot reach it ({reason})") from exc
    n = workers or os.cpu_count() or 1
    with _workers_ignore_sigint():
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host=LOOPBACK,
            dashboard_address=dashboard,
            silence_logs=logging.ERROR,  # the workers' own: no cancelled task's warning
        )
    return Client(cluster)


@contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """The embedded workers start with SIGINT ignored (a process started so keeps Python's
    KeyboardInterrupt off): a Ctrl-C at the terminal, which reaches the whole process group,
    stops the command, which closes its workers, instead of ending each worker with a
    traceback. A Ctrl-C in the second the cluster starts is lost."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _reachable(scheduler: str, timeout_s: float) -> None:
    """A TCP connection to the scheduler's address can be made (refused: at once)."""
    target = scheduler.removeprefix("tcp://")
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--scheduler {scheduler}: expected tcp://HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ValueError(f"--scheduler {scheduler}: cannot reach it ({reason})") from exc


def close_client(client: Any) -> None:
    """Close a client and, for an embedded cluster, the cluster with its workers. Closed while
    an interrupt (Ctrl-C, SIGTERM) propagates, quietly: the tasks it cut off end with Dask's
    and asyncio's tracebacks otherwise, after the command has said what it stored."""
    if isinstance(sys.exc_info()[1], KeyboardInterrupt):
        for name in ("asyncio", "distributed"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
    cluster = getattr(client, "cluster", None)
    client.close()
    if cluster is not None:
        cluster.close()


def _run_one(cells: list[tuple[str, dict[str, dict[str, Any]]]]) -> list[dict[str, Any]]:
    return [run_cell(*cells[0])]


def batches(cells: dict[str, Cell], size: int) -> list[list[str]]:
    """The keys to compute, as Dask tasks: the cells of one group (the same labels but the
    seed) together, up to `size` per task, through the ensemble loop."""
    groups: dict[str, list[str]] = {}
    for key, cell in cells.items():
        groups.setdefault(cell.group, []).append(key)
    return [keys[i : i + size] for keys in groups.values() for i in range(0, len(keys), size)]


def _not_stored(campaign: Campaign, out: Path, outcome: Outcome) -> list[Cell]:
    """The cells without a stored result; the stored ones go into outcome as reused."""
    todo: list[Cell] = []
    for cell in campaign.cells:
        record = load_stored(out, cell)
        if record is None:
            todo.append(cell)
        else:
            outcome.stored[cell.key] = record
            outcome.reused.append(cell.key)
    return todo


def _compute(
    client: Any,
    unique: dict[str, Cell],
    batch: int,
    out: Path,
    outcome: Outcome,
    bar: Progress | None,
) -> None:
    """Submit the cells in batches, store each result as it comes."""
    from distributed import as_completed

    futures = {}
    for keys in batches(unique, batch):
        cells = [(unique[k].data["name"], unique[k].params) for k in keys]
        task = run_batch if len(cells) > 1 else _run_one
        # a key Dask has never seen: for a key it still holds (another batching of the same
        # cells, submitted before) it would hand back that task's result
        name = f"cells-{keys[0][:16]}x{len(keys)}-{uuid.uuid4().hex[:12]}"
        futures[client.submit(task, cells, key=name, pure=False)] = keys
    for future in as_completed(futures):
        keys = futures.pop(future)
        results = future.result()
        future.release()  # stored: the cluster forgets it, a lost worker cannot take it along
        # and have it computed again
        ok = True
        for key, result in zip(keys, results, strict=True):
            if "batch" in result:  # computed with these mates in one ensemble batch: a rerun
                result = {**result, "batch_keys": keys}  # of it computes the same batch
            record = store(out, unique[key], result)
            outcome.stored[key] = record
            outcome.computed.append(key)
            ok = ok and bool(record["ok"])
        if bar is not None:
            bar.update(unique[keys[0]].group, ok, len(keys))


def run_campaign(
    campaign: Campaign,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: TextIO | None = sys.stderr,
    client: Any = None,
    timeout_s: float = 10.0,
    batch: int = 16,
    dashboard: str | None = DEFAULT_DASHBOARD,
) -> Outcome:
    """Every cell's result, computing only the ones not stored yet; the cells of a group (all
    but the seed alike) run `batch` at a time through the ensemble loop."""
    if not (isinstance(batch, int) and batch >= 1):
        raise ValueError(f"--batch must be an integer >= 1, got {batch!r}")
    started = time.monotonic()
    outcome = Outcome()
    todo = _not_stored(campaign, out, outcome)
    unique = {c.key: c for c in todo}  # two identical cells are one computation
    own = client is None and bool(unique)
    if own:  # before the header: an unreachable scheduler is the one line the user sees
        client = client_for(scheduler, workers, timeout_s, dashboard)
    bar = Progress(
        len(campaign.cells), len(campaign.cells) - len(todo), progress or sys.stderr, "campaign"
    )
    if progress is not None:
        progress.write(
            f"campaign {campaign.name}: {len(campaign.cells)} cells, {len(outcome.reused)} stored, "
            f"{len(unique)} to run\n"
        )
    if unique:
        try:
            _compute(client, unique, batch, out, outcome, bar if progress is not None else None)
        finally:
            if own:
                close_client(client)
    outcome.wall_s = time.monotonic() - started
    return outcome
