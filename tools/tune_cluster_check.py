"""Issue 27's acceptance on the cluster: one small `dp-hil tune` study run three ways, its trials
compared, the wall times said.

    python tools/tune_cluster_check.py [--out runs/tune_cluster] [--trials 24] [--port 8799]

1. embedded: the default LocalCluster (a single-threaded worker process per core);
2. external: `dask scheduler` on the loopback address and two `dask worker` processes of one
   thread each, the study given `--scheduler tcp://127.0.0.1:PORT`;
3. interrupted: on the embedded cluster, SIGINT a few seconds into its second batch: exit 130,
   none of its processes left, the cut batch's trials stored as RUNNING; then the same command
   again resumes it.

Every trial (number, state, candidate, objectives) of 2 and of 3 must equal 1's: exit 1 if not.
The scheduler and the workers are stopped by their process groups however it ends.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import psutil

BIN = Path(sys.executable).parent
SCENARIO = "config/scenarios/sea_moderate.yaml"
STUDY = ["--law", "pid", "--thrust-limits", "4,4,2", "--seeds", "4", "--held-out", "4",
         "--duration", "30", "--batch", "8"]  # fmt: skip
ENV = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def tune_argv(trials: int, out: Path, *extra: str) -> list[str]:
    return [str(BIN / "dp-hil"), "tune", SCENARIO, *STUDY, "--trials", str(trials),
            "--out", str(out), *extra]  # fmt: skip


def timed(argv: list[str]) -> float:
    started = time.monotonic()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=ENV)
    return time.monotonic() - started


@contextmanager
def external_cluster(port: int) -> Iterator[str]:
    """`dask scheduler` and two `dask worker`s on 127.0.0.1, each in its own process group."""
    from distributed import Client

    address = f"tcp://127.0.0.1:{port}"

    def spawn(*argv: str) -> subprocess.Popen[bytes]:
        return subprocess.Popen([str(BIN / "dask"), *argv], env=ENV, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip

    procs = [spawn("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")]
    try:
        time.sleep(2.0)
        for _ in range(2):
            procs.append(spawn("worker", address, "--nthreads", "1", "--nworkers", "1",
                               "--no-dashboard", "--host", "127.0.0.1"))  # fmt: skip
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def interrupted(argv: list[str], after: str, delay_s: float) -> dict[str, Any]:
    """Run argv, SIGINT it `delay_s` after `after` shows on its stderr; its exit code, the
    processes it had that outlived it, and its wall time."""
    started = time.monotonic()
    proc = subprocess.Popen(argv, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    assert proc.stderr is not None
    for line in proc.stderr:
        sys.stderr.write("  | " + line)
        if after in line:
            break
    time.sleep(delay_s)
    family = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGINT)
    tail = proc.stderr.read()
    sys.stderr.write("".join("  | " + line + "\n" for line in tail.splitlines()))
    code = proc.wait(timeout=120)
    time.sleep(2.0)
    left = [p.pid for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    return {"code": code, "children": len(family), "left": left,
            "wall_s": time.monotonic() - started}  # fmt: skip


def states(out: Path) -> dict[str, int]:
    import optuna

    storage = f"sqlite:///{out / 'study.db'}"
    counts: dict[str, int] = {}
    for summary in optuna.get_all_study_summaries(storage):
        study = optuna.load_study(study_name=summary.study_name, storage=storage)
        for t in study.trials:
            counts[t.state.name] = counts.get(t.state.name, 0) + 1
    return counts


def trials(out: Path) -> list[tuple[Any, ...]]:
    """Every trial's number, state, candidate and objectives, then the knee and its held-out
    figures: what must not depend on the cluster or on a stop."""
    front = json.loads((out / "front.json").read_text())
    rows = [(t["number"], t["state"], json.dumps(t["params"], sort_keys=True),
             json.dumps(t["values"])) for t in front["trials"]]  # fmt: skip
    return [*rows, ("knee", json.dumps(front["knee"], sort_keys=True)),
            ("held out", json.dumps(front["held_out"], sort_keys=True))]  # fmt: skip


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("runs/tune_cluster"))
    p.add_argument("--trials", type=int, default=24)
    p.add_argument("--port", type=int, default=8799)
    args = p.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    walls = {"embedded": timed(tune_argv(args.trials, args.out / "embedded"))}
    print(f"embedded cluster: {walls['embedded']:.0f} s", flush=True)
    with external_cluster(args.port) as address:
        walls["external"] = timed(tune_argv(args.trials, args.out / "external", "--scheduler",
                                            address))  # fmt: skip
    print(f"external scheduler, two workers: {walls['external']:.0f} s", flush=True)
    cut = tune_argv(args.trials, args.out / "interrupted")
    stop = interrupted(cut, after=f"8/{args.trials}:", delay_s=4.0)
    stored = states(args.out / "interrupted")
    print(f"interrupted in its second batch: exit {stop['code']} after {stop['wall_s']:.0f} s; "
          f"{stop['children']} processes of it, {len(stop['left'])} left; stored {stored}",
          flush=True)  # fmt: skip
    walls["resumed"] = timed(cut)
    print(f"resumed: {walls['resumed']:.0f} s", flush=True)
    reference = trials(args.out / "embedded")
    ok = stop["code"] == 130 and not stop["left"] and stored.get("RUNNING", 0) > 0
    for name in ("external", "interrupted"):
        same = trials(args.out / name) == reference
        ok &= same
        print(f"{name}: {len(reference) - 2} trials, the knee and its held-out figures "
              + ("identical to the embedded study's" if same
                 else "DIFFER from the embedded study's"))  # fmt: skip
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
