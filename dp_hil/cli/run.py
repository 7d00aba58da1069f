"""`dp-hil run`: a scenario through the node graph (one process per node), recorded and
analysed; see dp_hil.graph.launcher.run_graph for what each option does."""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

from dp_common.choices import LifecycleFrom, Mode, values
from dp_hil.cli import options
from dp_hil.cli.common import FAILED_MARK, load
from dp_hil.graph.lifecycle_policy import OnDeparture
from dp_hil.graph.policies import OnDiskFull, OnNodeExit, SensorInput, SensorQos, Split

NAME = "run"
HELP = "run a scenario through the node graph (one process per node)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    options.scenario(p)
    options.timing(p)
    options.json_flag(p, "print the metrics JSON on stdout")
    options.output(p, "the run's folder (default runs/<scenario>-<mode>-<time>/)")
    p.add_argument(
        "--strict", action="store_true",
        help="refuse a scenario whose steady disturbance the thrusters cannot hold; exit 1 if "
        "the metrics read back from the bag differ from the live run's",
    )  # fmt: skip
    options.mode(
        p, Mode.LOCKSTEP, "lockstep: plant owns /clock, deterministic; realtime: wall clock"
    )
    options.domain(p)
    p.add_argument("--namespace", default="/cs2", help="vessel namespace (default /cs2)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    _policies(p)
    p.add_argument(
        "--compare-simulate", action="store_true",
        help="also run the in-process loop and print the largest deviation per signal",
    )  # fmt: skip
    options.rt_priority(p)
    options.executor(p)
    _hosts(p)
    p.add_argument(
        "--foxglove", type=options.count(0), nargs="?", const=8765, default=None,
        metavar="PORT", help="also serve a Foxglove live view of the run on "
        "ws://127.0.0.1:PORT (default 8765; open it with config/foxglove/dp_hil.json)",
    )  # fmt: skip
    p.add_argument(
        "--consequence", type=options.number(0.0, 10.0, above=True), nargs="?", const=0.5,
        default=None, metavar="HZ", help="also run the online consequence analysis (each "
        "single thruster lost against the observer's d_hat; a WARN on /diagnostics) at HZ "
        "(default 0.5)",
    )  # fmt: skip
    p.add_argument(
        "--nmea", type=udp_target, nargs="?", const=("127.0.0.1", 10110), default=None,
        metavar="[HOST:]PORT", help="also send the vessel's sensors as NMEA 0183 over UDP "
        "(GGA, GST, RMC, VTG, ZDA, HDT, ROT, MWV; default 127.0.0.1:10110)",
    )  # fmt: skip
    p.add_argument(
        "--sensor-input", choices=values(SensorInput), default=SensorInput.NATIVE.value,
        help="what the control side reads the vessel's sensors from: native (the plant's "
        "sensors/pose), nmea (the NMEA output over UDP, read back by the sensor input node), "
        "navsat (NavSatFix + Imu as a vessel's ROS drivers publish them)",
    )  # fmt: skip
    p.add_argument(
        "--commands-udp", action="store_true",
        help="the allocator sends its commands as a DP computer that speaks no ROS does, the UDP "
        "command datagram ($PDPHT, docs/hil_interfaces.md), to the vessel's commands_udp bridge "
        "(realtime: the plant applies the latest one, command_timing latest)",
    )  # fmt: skip
    options.figures(p)


def udp_target(text: str) -> tuple[str, int]:
    """[HOST:]PORT as (host, port); host defaults to the loopback address."""
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected [HOST:]PORT") from None
    if not 1 <= number <= 65533:
        raise argparse.ArgumentTypeError(f"{text!r}: the port must be 1-65533")
    return host or "127.0.0.1", number


def _policies(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--on-node-exit", choices=values(OnNodeExit), default=OnNodeExit.RESPAWN.value,
        help="a control-side node that exits during the run: abort, continue without it (the "
        "plant's watchdog: zero thrust), or respawn it (default); the plant always aborts",
    )  # fmt: skip
    p.add_argument(
        "--on-lifecycle-departure", choices=values(OnDeparture),
        default=OnDeparture.RESTORE.value,
        help="a node that leaves active without the launcher asking (anyone's `ros2 lifecycle "
        "set`): restore it (default) or only report it (e.g. to pause the plant by hand)",
    )  # fmt: skip
    p.add_argument(
        "--lifecycle-from", choices=values(LifecycleFrom), default=LifecycleFrom.ANY.value,
        help="who may change a node's lifecycle state: any client (default) or only the "
        "launcher (a request while another client is there is refused; docs/security.md)",
    )  # fmt: skip
    p.add_argument(
        "--on-disk-full", choices=values(OnDiskFull), default=OnDiskFull.STOP.value,
        help="the recorder closed the bag early (full disk; the bag stays valid): stop the run "
        "(default) or continue it unrecorded (metrics from the live samples)",
    )  # fmt: skip
    p.add_argument(
        "--secure", nargs="?", const="auto", default=None, metavar="KEYSTORE",
        help="run every process under DDS-Security (enclave /dp_hil, Enforce) with this "
        "keystore (default <out>/keystore, made if missing): strangers can neither read nor "
        "command; needs a Fast DDS with security (tools/secure_middleware.sh, docs/security.md)",
    )  # fmt: skip


def _hosts(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--split", choices=values(Split), default=None,
        help="netns: the vessel (plant) and the control computer (the rest) in two network "
        "namespaces joined by a veth pair, DDS over UDP across it (needs root; "
        "docs/performance.md)",
    )  # fmt: skip
    p.add_argument(
        "--link", type=options.link_spec, default=None, metavar="delay=MS,jitter=MS,loss=P",
        help="with --split netns: a link with this one-way delay, jitter (standard deviation) "
        "and loss (fraction or percent) between the two hosts, emulated in user space "
        "(dp_hil.graph.link); e.g. delay=10,jitter=1,loss=1%%",
    )  # fmt: skip
    p.add_argument(
        "--sensor-qos", choices=values(SensorQos), default=SensorQos.RELIABLE.value,
        help="QoS of the sensor path (sensors/pose, sensors/twist): reliable (default) or "
        "best_effort (a lost sample is not repeated)",
    )  # fmt: skip


def _keystore(secure: str | None, out: Path) -> Path | None:
    """--secure's keystore: the one given, or <out>/keystore (made by the launcher)."""
    if secure is None:
        return None
    return out / "keystore" if secure == "auto" else Path(secure)


def main(args: argparse.Namespace) -> int:
    from dp_hil.graph.launcher import RunError, default_out_dir, run_graph

    scn = load(args)
    if args.link is not None and args.split is None:
        raise ValueError("--link needs --split netns (two hosts)")
    if args.foxglove is not None and importlib.util.find_spec("foxglove") is None:
        raise ValueError("--foxglove needs the Foxglove SDK: pip install foxglove-sdk")
    out = args.out or default_out_dir(scn, args.mode)
    try:
        result = run_graph(
            scn, args.mode, out, args.domain_id, args.namespace,
            progress=None if args.quiet else sys.stderr, rt_priority=args.rt_priority,
            record=not args.no_record, on_node_exit=args.on_node_exit,
            on_disk_full=args.on_disk_full, executor=args.executor, split=args.split,
            link=args.link, sensor_qos=args.sensor_qos, foxglove_port=args.foxglove,
            consequence_hz=args.consequence, nmea=args.nmea, sensor_input=args.sensor_input,
            commands_udp=args.commands_udp,
            lifecycle_from=args.lifecycle_from,
            on_lifecycle_departure=args.on_lifecycle_departure,
            secure=_keystore(args.secure, out),
        )  # fmt: skip
    except RunError as exc:
        print(f"dp-hil run: error: {exc}", file=sys.stderr)
        if str(exc).startswith("--secure:"):  # nothing ran: a usage problem of this machine
            return 2
        if out.is_dir():  # what the run left (logs, a partial bag) is kept, marked as failed
            (out / FAILED_MARK).write_text(f"dp-hil run did not finish:\n{exc}\n")
            print(f"dp-hil run: the partial run in {out} is marked {FAILED_MARK}", file=sys.stderr)
        return 1
    return _report(args, scn, result)


def _report(args: argparse.Namespace, scn: Any, result: Any) -> int:
    graph = result.metrics["graph"]
    stream = sys.stderr if args.json else sys.stdout
    print(
        f"graph run ({graph['mode']}): {graph['wall_time_s']:.1f} s wall, "
        f"real-time factor {graph['real_time_factor']:.2f}, deadline misses "
        f"{graph['deadline_misses']}, loop latency p50 {graph['latency_p50_ms']} ms / "
        f"p99 {graph['latency_p99_ms']} ms"
        + (
            f", commands late {graph['late_latencies']} / too late {graph['too_late_latencies']}"
            " (over min(0.2 period, 5 ms) / min(period, 50 ms))"
            if graph["mode"] == "realtime"
            else ""
        )
        + f"; artefacts in {result.out_dir}",
        file=stream,
    )
    for event in graph.get("node_events", []):
        print(f"  event at sample {event['sample']}: {event['message']}", file=stream)
    options.report(scn.name, result.metrics, args.json)
    if not args.no_record and _against_the_bag(args, result, stream):
        return 1
    if args.compare_simulate:
        from dp_hil.sim.closed_loop import simulate

        deviation = result.trajectory.max_deviation(simulate(scn))
        (result.out_dir / "deviation_from_simulate.json").write_text(
            json.dumps(deviation, indent=2) + "\n"
        )
        print(
            "max |graph - in-process| per signal: "
            + ", ".join(f"{k} {v:.3g}" for k, v in deviation.items()),
            file=stream,
        )
    return 0


def _against_the_bag(args: argparse.Namespace, result: Any, stream: Any) -> bool:
    """The metrics read back from the bag against the live run's (like with like); True when
    they differ and --strict makes that a failure."""
    from dp_hil.analysis.report import analyze_bag
    from dp_hil.sim.metrics import compute_metrics

    bag = result.out_dir / "bag"
    run, bag_metrics, report_path = analyze_bag(
        bag, result.out_dir, style=options.figure_style(args)
    )
    live = compute_metrics(result.trajectory, run.eta_d)  # against the setpoint the bag ends with
    differ = sorted(k for k in live if live[k] != bag_metrics.get(k))
    verdict = "equal the live run" if not differ else f"differ from the live run in {differ}"
    early = result.metrics["graph"]["recording"].get("closed_early")
    if early:  # --on-disk-full continue
        verdict += f" (the bag was closed early: {early}; it holds the run up to then)"
    print(f"bag {bag}: metrics read back from the bag {verdict}; report {report_path}", file=stream)
    return bool(differ) and args.strict
