"""`dp-hil run`: start the nodes as OS processes, bring them up through their lifecycle, run,
stop, report (the phases: dp_hil.graph.graph_run.GraphRun; the options: RunOptions).

The launcher's own rclpy node (RunMonitor) publishes the setpoint and drives the lifecycle
transitions (dp_hil.graph.lifecycle: configure all, activate the control side, the recorder,
then the plant); it follows the run on the nodes' /diagnostics. The run's trajectory comes from
the bag when the run is recorded; the launcher subscribes (raw, no deserialization) to the chain
topics itself only when nothing else keeps them: without recording, or with --on-disk-full
continue (the live samples stand in for a bag closed early). A second lossless reader on every
chain topic doubled the recorder's cost to every publisher (docs/performance.md). The plant
deactivates itself when the run is over. Which topics exist, who reads them and how many
messages a run has: the topic table.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any, TextIO

from dp_common.choices import Mode
from dp_hil.graph.graph_run import GraphRun, RunError, RunResult, default_out_dir
from dp_hil.graph.netns import SplitError, two_hosts
from dp_hil.graph.options import RunOptions
from dp_hil.graph.policies import Split
from dp_hil.graph.processes import PROFILE_ENV, in_netns
from dp_hil.ros.process import StopFlag
from dp_hil.scenario.scenario import Scenario

__all__ = ["RunError", "RunOptions", "RunResult", "default_out_dir", "run_graph"]


def run_graph(
    scn: Scenario,
    mode: Mode | str = Mode.LOCKSTEP,
    out_dir: Path | None = None,
    domain_id: int | None = None,
    namespace: str = "/cs2",
    progress: TextIO | None = sys.stderr,
    **options: Any,
) -> RunResult:
    """Run the scenario through the node graph; raises RunError naming what went wrong, and
    ValueError naming a bad option (RunOptions checks them all before anything starts).

    options: the other RunOptions fields.
    param_overrides: per-node parameter values applied on top of the scenario's.
    record: also run the recorder (started and configured first, stopped first) into <out>/bag.
    on_node_exit: when a control-side node (observer, controller, allocator) exits during the
    run: abort the run, continue without it (the plant's watchdog holds the safe state), or
    respawn it (at most MAX_RESPAWNS times; it is configured and activated again and control
    resumes). The plant or the recorder exiting, a node refusing its parameters, or any exit
    during bring-up always aborts. Each fault and recovery is an event on /diagnostics
    (dp_hil/launcher, so in the bag) and in metrics["graph"]["node_events"].
    on_disk_full: when the recorder closes the bag early (the disk under it is full; the bag is
    valid up to then): stop the run (RunError naming the bag) or continue it unrecorded (the
    metrics from the live samples; metrics["graph"]["recording"] says what the bag lacks).
    executor: the nodes' executor, "events" (default) or "single" (dp_hil.ros.process).
    split: "netns" runs the vessel (plant) and the control side (everything else, the
    launcher's own node too) in two network namespaces joined by a veth pair, DDS over UDP
    across it (dp_hil.graph.netns; needs root); None: one host.
    link: with split, the link's delay, jitter and loss (dp_hil.graph.link, in user space);
    None: a plain veth pair. Counters in metrics["graph"]["split"]["link"].
    sensor_qos: the sensor path's QoS (sensors/pose, sensors/twist): "reliable" (the table's)
    or "best_effort" (volatile; a lost sample is not repeated, the observer goes on without it).
    foxglove_port: also run the Foxglove live view (dp_hil.viz.foxglove_node) on this port
    (0: any free one; its log says which); None: no live view.
    lifecycle_from: "any" (every client of a node's lifecycle services) or "manager" (the nodes
    take transitions only while the launcher is their only lifecycle client; dp_hil.ros.node).
    Supervision: a node that leaves active without the launcher asking is brought back
    (on_lifecycle_departure restore) or only reported (report: e.g. an operator pausing the
    plant by hand), an event in metrics["graph"]["node_events"] and a record in
    ["lifecycle_departures"]; the
    vessel leaving every plausible state fails the run (dp_plant.plausibility).
    secure: a DDS-Security keystore (dp_hil.graph.keystore; made there when the directory does
    not exist): every process, the launcher's own node too, runs in its enclave /dp_hil with
    the strategy Enforce. RunError (before any process starts) when this python's middleware
    has no security libraries, saying how to get them.
    """
    opts = RunOptions(
        mode=Mode(mode), out_dir=out_dir, domain_id=domain_id, namespace=namespace, **options
    )
    if opts.out_dir is None:
        opts = _with_out_dir(opts, default_out_dir(scn, str(opts.mode)))
    if opts.split == Split.NETNS:
        return _run_split(scn, opts, progress)
    return GraphRun(scn, opts, progress).run()


def _with_out_dir(opts: RunOptions, out: Path) -> RunOptions:
    from dataclasses import replace

    return replace(opts, out_dir=out)


def _run_split(scn: Scenario, opts: RunOptions, progress: TextIO | None) -> RunResult:
    """The run with --split netns: the namespaces made here, the launcher itself in a child
    process in the control namespace (Fast DDS reads its profile once per process: the child's
    is the control side's, and this process keeps its own for later runs)."""
    out = opts.out_dir
    assert out is not None
    try:
        with two_hosts(out / "netns", link=opts.link) as sides:
            job, answer = out / "netns" / "job.pickle", out / "netns" / "result.pickle"
            job.write_bytes(
                pickle.dumps(
                    {"scn": scn, "options": opts, "sides": sides, "progress": progress is not None}
                )
            )
            env = {
                **os.environ,
                PROFILE_ENV: str(sides["control"].profile),
                "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
            }
            cmd = [sys.executable, "-m", "dp_hil.graph.launcher", str(job), str(answer)]
            log_path = out / "logs" / "launcher.log"
            log_path.parent.mkdir(parents=True, exist_ok=True)
            # Ctrl-C reaches the child too: it stops the run, then this process goes on
            with StopFlag(), log_path.open("w") as log:
                child = subprocess.Popen(
                    cmd,
                    env=env,
                    stdout=log,
                    stderr=sys.stderr if progress is not None else log,
                    preexec_fn=in_netns(sides["control"].netns),
                )
                child.wait()
            if not answer.exists():
                raise RunError(
                    f"the control side's launcher exited with code {child.returncode}; its log "
                    f"{log_path}:\n{log_path.read_text(errors='replace')[-2000:]}"
                )
            outcome = pickle.loads(answer.read_bytes())
    except SplitError as exc:
        raise RunError(str(exc)) from exc
    if isinstance(outcome, BaseException):
        raise outcome
    result: RunResult = outcome
    counters = out / "netns" / "link.json"
    if opts.link is not None and counters.exists():  # written by the wire when it stopped
        result.metrics["graph"]["split"]["link"] = json.loads(counters.read_text())
        (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    return result


def _split_child(job: Path, answer: Path) -> int:
    """In the control namespace: run the job, write the RunResult or the error."""
    args = pickle.loads(job.read_bytes())
    progress = sys.stderr if args["progress"] else None
    try:
        outcome: Any = GraphRun(args["scn"], args["options"], progress, args["sides"]).run()
    except (RunError, ValueError) as exc:
        outcome = exc
    answer.write_bytes(pickle.dumps(outcome))
    return 0


if __name__ == "__main__":  # the split run's control side (_run_split)
    # through the module's own name, so that what it pickles is importable by the parent
    from dp_hil.graph import launcher

    raise SystemExit(launcher._split_child(Path(sys.argv[1]), Path(sys.argv[2])))
