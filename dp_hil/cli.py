"""`dp-hil` command line: simulate (in-process), run (node graph)."""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dp_common.params import EXECUTORS
from dp_hil.analysis.metrics import compute_metrics, summary_lines
from dp_hil.scenario.scenario import Scenario, load_scenario


def _timing_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML, e.g. config/scenarios/paper.yaml")
    p.add_argument("--duration", type=float, default=None, help="override duration_s [s]")
    p.add_argument("--rate-hz", type=float, default=None, help="override rate_hz [Hz]")
    p.add_argument("--json", action="store_true", help="print the metrics JSON on stdout")
    p.add_argument("--out", type=Path, default=None, help="directory for the run's artefacts")
    p.add_argument(
        "--strict",
        action="store_true",
        help="refuse a scenario whose steady disturbance the thrusters cannot hold; `run`: "
        "exit 1 if the metrics read back from the bag differ from the live run's",
    )


def _load(args: argparse.Namespace) -> Scenario:
    scn = load_scenario(args.scenario).with_timing(args.duration, args.rate_hz)
    check_feasibility(scn, getattr(args, "strict", False))
    return scn


def report(scn: Scenario, metrics: dict[str, Any], as_json: bool) -> None:
    """Human summary (stderr when JSON goes to stdout) and the metrics JSON."""
    stream = sys.stderr if as_json else sys.stdout
    for line in summary_lines(scn.name, metrics):
        print(line, file=stream)
    if as_json:
        print(json.dumps(metrics, indent=2))


def cmd_simulate(args: argparse.Namespace) -> int:
    from dp_hil.sim.closed_loop import simulate

    scn = _load(args)
    traj = simulate(scn)
    metrics = compute_metrics(traj, scn.eta_d)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        traj.save_npz(str(args.out / "trajectory.npz"))
        (args.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    report(scn, metrics, args.json)
    return 0


def _link_spec(text: str) -> Any:
    from dp_hil.graph.link import LinkSpec

    try:
        return LinkSpec.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _dashboard(text: str) -> str | None:
    """HOST:PORT for a Dask dashboard, or none."""
    if text == "none":
        return None
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT or none, got {text!r}")
    return text


def _keystore(secure: str | None, out: Path) -> Path | None:
    """--secure's keystore: the one given, or <out>/keystore (made by the launcher)."""
    if secure is None:
        return None
    return out / "keystore" if secure == "auto" else Path(secure)


FAILED_MARK = "FAILED.txt"  # in a run's folder: the run did not finish, and why


def cmd_run(args: argparse.Namespace) -> int:
    from dp_hil.graph.launcher import RunError, default_out_dir, run_graph

    scn = _load(args)
    if args.link is not None and args.split is None:
        print("dp-hil run: error: --link needs --split netns (two hosts)", file=sys.stderr)
        return 2
    if args.foxglove is not None and importlib.util.find_spec("foxglove") is None:
        raise ValueError("--foxglove needs the Foxglove SDK: pip install foxglove-sdk")
    out = args.out or default_out_dir(scn, args.mode)
    try:
        result = run_graph(
            scn,
            mode=args.mode,
            out_dir=out,
            domain_id=args.domain_id,
            namespace=args.namespace,
            progress=None if args.quiet else sys.stderr,
            rt_priority=args.rt_priority,
            record=not args.no_record,
            on_node_exit=args.on_node_exit,
            on_disk_full=args.on_disk_full,
            executor=args.executor,
            split=args.split,
            link=args.link,
            sensor_qos=args.sensor_qos,
            foxglove_port=args.foxglove,
            lifecycle_from=args.lifecycle_from,
            on_lifecycle_departure=args.on_lifecycle_departure,
            secure=_keystore(args.secure, out),
        )
    except RunError as exc:
        if str(exc).startswith("--secure:"):  # nothing ran: a usage problem of this machine
            print(f"dp-hil run: error: {exc}", file=sys.stderr)
            return 2
        print(f"dp-hil run: error: {exc}", file=sys.stderr)
        if out.is_dir():  # what the run left (logs, a partial bag) is kept, marked as failed
            (out / FAILED_MARK).write_text(f"dp-hil run did not finish:\n{exc}\n")
            print(f"dp-hil run: the partial run in {out} is marked {FAILED_MARK}", file=sys.stderr)
        return 1
    graph = result.metrics["graph"]
    stream = sys.stderr if args.json else sys.stdout
    print(
        f"graph run ({graph['mode']}): {graph['wall_time_s']:.1f} s wall, "
        f"real-time factor {graph['real_time_factor']:.2f}, deadline misses "
        f"{graph['deadline_misses']}, loop latency p50 {graph['latency_p50_ms']} ms / "
        f"p99 {graph['latency_p99_ms']} ms; artefacts in {result.out_dir}",
        file=stream,
    )
    for event in graph.get("node_events", []):
        print(f"  event at sample {event['sample']}: {event['message']}", file=stream)
    report(scn, result.metrics, args.json)
    bag = result.out_dir / "bag"
    if not args.no_record:
        from dp_hil.analysis.metrics import compute_metrics
        from dp_hil.analysis.report import analyze_bag

        run, bag_metrics, report_path = analyze_bag(bag, result.out_dir, style=figure_style(args))
        # like with like: the live samples against the setpoint the bag ends with
        live = compute_metrics(result.trajectory, run.eta_d)
        differ = sorted(k for k in live if live[k] != bag_metrics.get(k))
        verdict = "equal the live run" if not differ else f"differ from the live run in {differ}"
        early = graph["recording"].get("closed_early")
        if early:  # --on-disk-full continue
            verdict += f" (the bag was closed early: {early}; it holds the run up to then)"
        print(
            f"bag {bag}: metrics read back from the bag {verdict}; report {report_path}",
            file=stream,
        )
        if differ and args.strict:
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


def cmd_params(args: argparse.Namespace) -> int:
    from dp_hil.scenario.params_file import params_file_data, params_yaml

    hold = args.duration == 0.0  # the plant's own default: step until stopped
    if hold:
        args.duration = None
    scn = _load(args)
    changed = scn.changed_parameters(args.mode)
    if hold:
        changed["plant"].pop("duration_s", None)
    data = params_file_data(changed, args.namespace, use_sim_time=args.mode == "lockstep")
    command = f"dp-hil params {args.scenario} --mode {args.mode}" + (" --duration 0" * hold)
    length = (
        "# The plant steps until it is stopped (duration_s 0); the vessel holds the setpoint.\n"
        if hold
        else f"# The plant stops stepping after duration_s {scn.duration_s:g} s.\n"
    )
    header = (
        f"# ROS parameters of the four dp_hil nodes for scenario {scn.name!r} ({args.mode}).\n"
        f"# Generated by: {command}\n"
        + length
        + "# Only values that differ from the nodes' own defaults are listed.\n"
        "# Use: ros2 launch dp_hil dp_hil.launch.py params_file:=<this file>, or per node\n"
        "#   ros2 run dp_hil <node> --ros-args --params-file <this file>\n"
        "# and `ros2 run dp_hil lifecycle_manager` (or ros2 lifecycle set) to bring them up.\n"
    )
    text = header + params_yaml(data)
    if args.out is None:
        sys.stdout.write(text)
    else:
        args.out.write_text(text)
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    from dp_hil.analysis.report import analyze_bag

    bag_dir = args.bag if args.bag.is_dir() else args.bag.parent
    out = args.out or bag_dir.parent  # runs/<run>/bag -> runs/<run>/report.md, as `run` does
    run, metrics, report_path = analyze_bag(args.bag, out, args.observer_gain, figure_style(args))
    if not run.complete:
        print(
            f"warning: {args.bag} is truncated (killed recorder?); "
            f"`dp-hil bag repair {args.bag}` makes it complete",
            file=sys.stderr,
        )
    if run.skipped:
        counts = ", ".join(f"{n} on {t}" for t, n in sorted(run.skipped.items()))
        print(f"warning: invalid records skipped: {counts}", file=sys.stderr)
    stream = sys.stderr if args.json else sys.stdout
    for line in summary_lines(run.name, metrics):
        print(line, file=stream)
    for g, est in metrics.get("observer_reestimate", {}).items():
        print(
            f"  offline observer K0 = {g} I: final |d_hat - d| "
            + ", ".join(f"{v:.2e}" for v in est["abs_error_final"])
            + f", within 1 % after {est['settling_time_1pct_s']} s",
            file=stream,
        )
    print(f"report {report_path}", file=stream)
    if args.json:
        print(json.dumps(metrics, indent=2))
    return 0


def figure_style(args: argparse.Namespace) -> Any:
    """The figures' FigureStyle from --format and --dpi."""
    from dp_hil.analysis.figures import FigureStyle

    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    return FigureStyle(formats=formats, dpi=args.dpi)


def add_figure_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--format",
        default="png",
        metavar="FMT[,FMT]",
        help="figure formats, any of png, pdf, svg (e.g. png,pdf; default png)",
    )
    parser.add_argument("--dpi", type=int, default=150, help="raster resolution (default 150)")


def cmd_compare(args: argparse.Namespace) -> int:
    from dp_hil.analysis.report import compare_bags

    out = args.out or Path("compare")
    metrics, path = compare_bags(args.bag_a, args.bag_b, out, figure_style(args))
    for key in ("final_position_error_m", "settling_time_s", "iae_position", "thrust_energy"):
        print(f"{key:24s} A {metrics['A'][key]!s:>24}  B {metrics['B'][key]!s:>24}")
    print(f"overlay {path}")
    return 0


def cmd_bag(args: argparse.Namespace) -> int:
    from dp_hil.bag.bagfile import read_bag, repair

    if args.action == "repair":
        before = read_bag(args.bag)
        if before.complete:
            print(f"{args.bag} is complete; nothing to repair")
            return 0
        kept, backup = repair(args.bag)
        times = [m.log_time for m in before.messages]
        span = (max(times) - min(times)) * 1e-9 if times else 0.0
        print(f"repaired {args.bag}: {kept} messages ({span:.2f} s) kept; original in {backup}")
        return 0
    contents = read_bag(args.bag)
    print(
        f"{args.bag}: {'complete' if contents.complete else 'TRUNCATED'}, "
        f"{len(contents.messages)} messages"
    )
    for name, info in sorted(contents.topics.items()):
        print(f"  {name:40s} {info.type:40s} {info.count:8d}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    import os

    from dp_hil.bag.replay import replay

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    sent = replay(
        args.bag, args.rate, args.topics, args.clock, args.domain_id, args.wait_subscribers
    )
    print(f"replayed {sent} messages from {args.bag}", file=sys.stderr)
    return 0


def check_feasibility(scn: Scenario, strict: bool) -> None:
    """Warn (error with strict) if the steady disturbance cannot be held within the limits."""
    for label, cfg, report in scn.feasibility():
        if not report.feasible:
            text = f"steady disturbance cannot be held ({label}): "
            text += report.describe(cfg.thruster_names)
            if strict:
                raise ValueError(text)
            print(f"warning: {text}", file=sys.stderr)


def cmd_feasibility(args: argparse.Namespace) -> int:
    scn = load_scenario(args.scenario)
    reports = scn.feasibility()
    for label, cfg, report in reports:
        print(f"{scn.name} ({label}): {report.describe(cfg.thruster_names)}")
    ok = all(report.feasible for _, _, report in reports)
    return 0 if ok or not args.strict else 1


def _pick_cell(campaign: Any, which: str) -> Any:
    if which.isdigit() and int(which) < len(campaign.cells):
        return campaign.cells[int(which)]
    found = [c for c in campaign.cells if c.key.startswith(which)]
    if len(found) != 1:
        raise ValueError(
            f"--graph {which}: give a cell index 0..{len(campaign.cells) - 1} or a unique key "
            f"prefix ({len(found)} cells match)"
        )
    return found[0]


def _graph_cell(args: argparse.Namespace, campaign: Any, out: Path) -> int:
    """One cell through the node graph (lockstep) against its in-process result."""
    from dp_hil.campaign.runner import load_stored
    from dp_hil.graph.launcher import run_graph
    from dp_hil.scenario.scenario import scenario_from_params
    from dp_hil.sim.closed_loop import simulate

    cell = _pick_cell(campaign, args.graph)
    scn = scenario_from_params(cell.data["name"], cell.params)
    result = run_graph(scn, "lockstep", out / "graph" / cell.key[:12], args.domain_id)
    deviation = result.trajectory.max_deviation(simulate(scn))
    worst = max(deviation.values())
    print(f"cell {cell.label} ({cell.key[:12]}): max |graph - in-process| = {worst:.3g}")
    stored = load_stored(out, cell)
    if stored is not None and stored.get("ok"):
        diffs = [
            abs(float(result.metrics[k]) - float(v))
            for k, v in stored["metrics"].items()
            if isinstance(v, int | float) and not isinstance(v, bool) and k in result.metrics
        ]
        print(f"  metrics against the stored cell: max |difference| = {max(diffs):.3g}")
    return 0 if worst < 1e-9 else 1


def cmd_campaign(args: argparse.Namespace) -> int:
    from dp_hil.campaign.runner import run_campaign
    from dp_hil.campaign.spec import load_campaign
    from dp_hil.campaign.summary import box_plots, groups, markdown, write_csv

    campaign = load_campaign(args.campaign)
    out = args.out or Path("runs") / "campaigns" / campaign.name
    if args.graph is not None:
        return _graph_cell(args, campaign, out)
    # SIGINT and SIGTERM end the campaign cleanly (workers closed, stored cells kept), also
    # where the shell started it with SIGINT ignored (a background job)
    import signal

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        outcome = run_campaign(
            campaign,
            out,
            args.scheduler,
            args.workers,
            timeout_s=args.connect_timeout,
            batch=args.batch,
            dashboard=args.dashboard,
        )
    except KeyboardInterrupt:
        stored = len(list((out / "cells").glob("*.json"))) if (out / "cells").exists() else 0
        print(
            f"\ncampaign interrupted: {stored} of {len(campaign.cells)} cells stored in {out}; "
            "the same command resumes with the rest",
            file=sys.stderr,
        )
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    summary = groups(campaign, outcome.stored)
    text = markdown(summary)
    print(text)
    (out / "campaign.md").write_text(
        f"# campaign {campaign.name}\n\n{len(campaign.cells)} cells; "
        "mean ± std [95 % interval of the mean] over the seeds\n\n" + text + "\n"
    )
    write_csv(summary, out / "campaign.csv")
    box_plots(summary, out / "figures")
    failed = [r for r in outcome.stored.values() if not r.get("ok")]
    print(
        f"{len(campaign.cells)} cells: {len(outcome.computed)} computed, "
        f"{len(outcome.reused)} reused, {len(failed)} failed; {outcome.wall_s:.1f} s; "
        f"results in {out}",
        file=sys.stderr,
    )
    for r in failed:
        print(f"  failed {r['labels']}: {r['error']}", file=sys.stderr)
    return 1 if failed else 0


def cmd_capability(args: argparse.Namespace) -> int:
    import time

    from dp_hil.analysis.baselines import LAWS
    from dp_hil.campaign.capability import Tolerance, capability, polar_plot, table
    from dp_hil.campaign.runner import client_for, close_client

    names = args.law or ["backstepping+observer", "pid"]
    unknown = [n for n in names if n not in LAWS]
    if unknown:
        raise ValueError(f"--law: unknown {unknown}; laws: {list(LAWS)}")
    if not 1.0 <= args.step_deg <= 90.0:
        raise ValueError(f"--step-deg must be in [1, 90], got {args.step_deg:g}")
    out = args.out or Path("runs") / "capability" / Path(args.scenario).stem
    tol = Tolerance(args.position_m, args.heading_deg, args.settle_s)
    started = time.monotonic()
    client = client_for(args.scheduler, args.workers, args.connect_timeout, args.dashboard)
    try:
        results = capability(
            Path(args.scenario),
            {n: LAWS[n] for n in names},
            client,
            args.step_deg,
            tol,
            args.max_wind,
            args.steps,
            args.duration,
            args.rate_hz,
        )
    finally:
        close_client(client)
    wall = time.monotonic() - started
    out.mkdir(parents=True, exist_ok=True)
    text = table(results)
    title = (
        f"DP capability, {Path(args.scenario).stem}: wind speed held [m/s, full scale]\n"
        f"within {tol.position_m * 1e3:.0f} mm / {tol.heading_deg:g} deg (model scale)"
    )
    polar_plot(results, out / "capability.png", title)
    (out / "capability.md").write_text(f"# {title}\n\n{text}\n")
    (out / "capability.json").write_text(json.dumps(results, indent=1) + "\n")
    runs = sum(r["runs"] for rows in results.values() for r in rows)
    print(text)
    print(
        f"{runs} time-domain runs in {wall:.1f} s wall; plot {out / 'capability.png'}",
        file=sys.stderr,
    )
    return 0


def cmd_baselines(args: argparse.Namespace) -> int:
    from dp_hil.analysis.baselines import graph, in_process, law_scenarios, table
    from dp_hil.graph.launcher import RunError

    how = [h.strip() for h in args.runs.split(",") if h.strip()]
    unknown = sorted(set(how) - {"simulate", "lockstep", "realtime"})
    if unknown or not how:
        raise ValueError(f"--runs: unknown {unknown}; use simulate, lockstep, realtime")
    out = args.out or Path("runs") / "baselines"
    runners = {
        h: in_process if h == "simulate" else graph(h, out, args.domain_id, args.rt_priority)
        for h in how
    }
    rows, failed = [], []
    scenarios = law_scenarios(Path(args.scenario))
    if args.laws is not None:
        wanted = [w.strip() for w in args.laws.split(",")]
        missing = [w for w in wanted if w not in dict(scenarios)]
        if missing:
            raise ValueError(f"--laws: unknown {missing}; rows: {[n for n, _ in scenarios]}")
        scenarios = [(n, s) for n, s in scenarios if n in wanted]
    from dp_hil.progress import Progress

    bar = Progress(len(scenarios) * len(runners), 0, sys.stderr, "baselines", "runs")
    for law, scn in scenarios:
        scn = scn.with_timing(args.duration, args.rate_hz)
        for h, runner in runners.items():
            try:
                rows.append((law, h, runner(scn)))
            except RunError as exc:
                failed.append(f"{law} ({h})")
                print(f"\n  FAILED {law} ({h}): {exc}", file=sys.stderr, flush=True)
                bar.update(f"{law} ({h})", False)
                continue
            bar.update(f"{law} ({h})", True)
    text = table(rows)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "baselines.md").write_text(text + "\n")
    (out / "baselines.json").write_text(
        json.dumps([{"law": law, "run": h, **m} for law, h, m in rows], indent=2) + "\n"
    )
    if failed:
        print(f"runs that failed: {failed}", file=sys.stderr)
        return 1
    return 0


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) < 1:
        raise ValueError(f"--sizes: comma-separated batch sizes >= 1, got {text!r}")
    return sizes


def cmd_bench_ensemble(args: argparse.Namespace) -> int:
    from dp_hil.sim.bench import benchmark, breakdown, breakdown_table, table

    sizes = _sizes(args.sizes)
    if not args.duration > 0:
        raise ValueError(f"--duration must be > 0 s, got {args.duration!r}")
    paths = [Path(p) for p in args.scenario]
    for p in paths:
        load_scenario(p)  # bad input fails before anything is timed
    rows = []
    for p in paths:
        rows.append(benchmark(p, sizes, args.duration))
        print(f"  done {p.stem}", file=sys.stderr, flush=True)
    text = table(rows, sizes)
    if not args.no_breakdown:
        for p in paths:
            ends = sorted({sizes[0], sizes[-1]})
            shares = {n: breakdown(p, n, min(args.duration, 5.0)) for n in ends}
            text += "\n\n" + breakdown_table(p.stem, shares)
    print(text)
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


def cmd_variants(args: argparse.Namespace) -> int:
    from dp_hil.analysis.variants import graph_runner, run_in_process, table, variant_scenarios

    runner = (
        graph_runner(args.out or Path("runs") / "variants", args.domain_id)
        if args.graph
        else run_in_process
    )
    from dp_hil.graph.launcher import RunError
    from dp_hil.progress import Progress

    rows = []
    failed = []
    variants = variant_scenarios(Path(args.scenario))
    bar = Progress(len(variants), 0, sys.stderr, "variants", "variants")
    for name, scn in variants:
        scn = scn.with_timing(args.duration, None)
        try:
            rows.append((name, runner(scn)))
        except RunError as exc:
            failed.append(name)
            print(f"\n  FAILED {name}: {exc}", file=sys.stderr, flush=True)
            bar.update(name, False)
            continue
        bar.update(name, True)
    text = table(rows)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "variants.md").write_text(text + "\n")
        (args.out / "variants.json").write_text(json.dumps(dict(rows), indent=2) + "\n")
    if failed:
        print(f"variants that could not run: {failed}", file=sys.stderr)
        return 1
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from dp_hil.graph.bench import bench, link_table, link_table_runs, table

    scn = load_scenario(args.scenario)
    result: Any
    if args.links:
        result = link_table_runs(
            scn, args.duration, args.rate, args.domain_id, sys.stderr, args.rt_priority
        )
        text = link_table(result)
    else:
        result = bench(
            scn,
            args.quick,
            args.domain_id,
            sys.stderr,
            args.rt_priority,
            args.profile,
            args.cprofile,
        )
        text = table(result)
    print(json.dumps(result, indent=2) if args.json else text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench.md").write_text(text + "\n")
        (args.out / "bench.json").write_text(json.dumps(result, indent=2) + "\n")
    return 0


def cmd_keystore(args: argparse.Namespace) -> int:
    from dp_hil.graph.keystore import ENCLAVES, create

    try:
        made = create(args.directory)
    except (RuntimeError, FileExistsError) as exc:
        raise ValueError(str(exc)) from exc
    for enclave, path in zip(ENCLAVES, made, strict=True):
        print(f"enclave {enclave.name}: {path}")
    print(
        "use: ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce "
        f"ROS_SECURITY_KEYSTORE={args.directory} ROS_SECURITY_ENCLAVE_OVERRIDE=/dp_hil "
        "dp-hil run ... (needs a Fast DDS built with security: docs/security.md)"
    )
    return 0


MAX_DOMAIN_ID = 232  # the largest id whose Fast DDS ports (7400 + 250 id + ...) fit in 16 bits


def domain_id(text: str) -> int:
    """A --domain-id: an integer 0..MAX_DOMAIN_ID."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise argparse.ArgumentTypeError(
            f"ROS domain ids are 0-{MAX_DOMAIN_ID} (Fast DDS's ports), got {value}"
        )
    return value


SCENARIO_HELP = "a scenario file (config/scenarios/*.yaml)"
DOMAIN_HELP = "ROS_DOMAIN_ID of the processes (0-232; default: $ROS_DOMAIN_ID or 0)"


def _described(sub: Any) -> None:
    """Every subcommand's -h starts with what it does (its one-line help)."""
    for name, parser in sub.choices.items():
        if not parser.description:
            helps = {a.dest: a.help for a in sub._choices_actions}
            parser.description = helps.get(name)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dp-hil", description=__doc__)
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p_sim = sub.add_parser("simulate", help="run a scenario in one process (no ROS)")
    _timing_args(p_sim)
    p_sim.set_defaults(func=cmd_simulate)
    p_run = sub.add_parser(
        "run", help="run a scenario through the node graph (one process per node)"
    )
    _timing_args(p_run)
    p_run.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: plant owns /clock, deterministic; realtime: wall clock",
    )
    p_run.add_argument(
        "--domain-id",
        type=domain_id,
        default=None,
        help="ROS_DOMAIN_ID for all processes, 0-232 (default: the environment's)",
    )
    p_run.add_argument("--namespace", default="/cs2", help="vessel namespace (default /cs2)")
    p_run.add_argument("--quiet", action="store_true", help="no progress lines")
    p_run.add_argument("--no-record", action="store_true", help="do not record a bag")
    p_run.add_argument(
        "--on-node-exit",
        choices=("abort", "continue", "respawn"),
        default="respawn",
        help="a control-side node that exits during the run: abort, continue without it (the "
        "plant's watchdog: zero thrust), or respawn it (default); the plant always aborts",
    )
    p_run.add_argument(
        "--on-lifecycle-departure",
        choices=("restore", "report"),
        default="restore",
        help="a node that leaves active without the launcher asking (anyone's `ros2 lifecycle "
        "set`): restore it (default) or only report it (e.g. to pause the plant by hand)",
    )
    p_run.add_argument(
        "--lifecycle-from",
        choices=("any", "manager"),
        default="any",
        help="who may change a node's lifecycle state: any client (default) or only the "
        "launcher (a request while another client is there is refused; docs/security.md)",
    )
    p_run.add_argument(
        "--secure",
        nargs="?",
        const="auto",
        default=None,
        metavar="KEYSTORE",
        help="run every process under DDS-Security (enclave /dp_hil, Enforce) with this "
        "keystore (default <out>/keystore, made if missing): strangers can neither read nor "
        "command; needs a Fast DDS with security (tools/secure_middleware.sh, docs/security.md)",
    )
    p_run.add_argument(
        "--on-disk-full",
        choices=("stop", "continue"),
        default="stop",
        help="the recorder closed the bag early (full disk; the bag stays valid): stop the run "
        "(default) or continue it unrecorded (metrics from the live samples)",
    )
    p_run.add_argument(
        "--compare-simulate",
        action="store_true",
        help="also run the in-process loop and print the largest deviation per signal",
    )
    p_run.add_argument(
        "--rt-priority",
        type=int,
        default=10,
        help="realtime mode: SCHED_FIFO priority of the nodes (0 = normal "
        "scheduling; needs CAP_SYS_NICE, else the nodes warn and run normally)",
    )
    p_run.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=None,
        help="the nodes' rclpy executor: events (default; rclpy.experimental.EventsExecutor) "
        "or single (SingleThreadedExecutor); docs/performance.md compares them",
    )
    p_run.add_argument(
        "--split",
        choices=("netns",),
        default=None,
        help="netns: the vessel (plant) and the control computer (the rest) in two network "
        "namespaces joined by a veth pair, DDS over UDP across it (needs root; "
        "docs/performance.md)",
    )
    p_run.add_argument(
        "--link",
        type=_link_spec,
        default=None,
        metavar="delay=MS,jitter=MS,loss=P",
        help="with --split netns: a link with this one-way delay, jitter (standard deviation) "
        "and loss (fraction or percent) between the two hosts, emulated in user space "
        "(dp_hil.graph.link); e.g. delay=10,jitter=1,loss=1%%",
    )
    p_run.add_argument(
        "--sensor-qos",
        choices=("reliable", "best_effort"),
        default="reliable",
        help="QoS of the sensor path (sensors/pose, sensors/twist): reliable (default) or "
        "best_effort (a lost sample is not repeated)",
    )
    p_run.add_argument(
        "--foxglove",
        type=int,
        nargs="?",
        const=8765,
        default=None,
        metavar="PORT",
        help="also serve a Foxglove live view of the run on ws://127.0.0.1:PORT (default 8765; "
        "open it in Foxglove with config/foxglove/dp_hil.json)",
    )
    add_figure_options(p_run)
    p_run.set_defaults(func=cmd_run)
    p_ana = sub.add_parser("analyze", help="metrics, the paper's figures and report.md of a bag")
    p_ana.add_argument("bag", type=Path, help="a rosbag2 bag directory (MCAP or sqlite3) or .mcap")
    p_ana.add_argument("--out", type=Path, default=None, help="default: beside the bag")
    p_ana.add_argument("--json", action="store_true", help="print the metrics JSON on stdout")
    p_ana.add_argument(
        "--observer-gain",
        type=float,
        action="append",
        default=[],
        help="re-run the observer offline with K0 = G I (repeatable)",
    )
    add_figure_options(p_ana)
    p_ana.set_defaults(func=cmd_analyze)
    p_cmp = sub.add_parser("compare", help="overlay two recorded runs")
    p_cmp.add_argument("bag_a", type=Path, help="run A's bag (its colour on every panel)")
    p_cmp.add_argument("bag_b", type=Path, help="run B's bag")
    p_cmp.add_argument("--out", type=Path, default=None, help="default: ./compare")
    add_figure_options(p_cmp)
    p_cmp.set_defaults(func=cmd_compare)
    p_bag = sub.add_parser("bag", help="bag tools: info, repair (a killed recorder's bag)")
    p_bag.add_argument(
        "action",
        choices=("info", "repair"),
        help="info: topics, counts, complete or not; repair: complete a killed recorder's bag",
    )
    p_bag.add_argument("bag", type=Path, help="the bag directory")
    p_bag.set_defaults(func=cmd_bag)
    p_rep = sub.add_parser("replay", help="republish a bag with its recorded timing")
    p_rep.add_argument("bag", type=Path, help="the bag directory (MCAP or sqlite3)")
    p_rep.add_argument("--rate", type=float, default=1.0, help="time scale (2 = twice as fast)")
    p_rep.add_argument("--topics", nargs="+", default=[], help="only these topics")
    p_rep.add_argument("--clock", action="store_true", help="publish /clock from the bag time")
    p_rep.add_argument("--domain-id", type=domain_id, default=None, help=DOMAIN_HELP)
    p_rep.add_argument(
        "--wait-subscribers",
        type=int,
        default=0,
        help="start once every topic has this many subscribers",
    )
    p_rep.set_defaults(func=cmd_replay)
    p_fea = sub.add_parser("feasibility", help="can the thrusters hold the steady disturbance?")
    p_fea.add_argument("scenario", help=SCENARIO_HELP)
    p_fea.add_argument("--strict", action="store_true", help="exit 1 when infeasible")
    p_fea.set_defaults(func=cmd_feasibility)
    p_var = sub.add_parser("variants", help="allocation x observer variants table of a scenario")
    p_var.add_argument("scenario", help=SCENARIO_HELP)
    p_var.add_argument("--graph", action="store_true", help="through the node graph (lockstep)")
    p_var.add_argument("--duration", type=float, default=None, help="override duration_s [s]")
    p_var.add_argument("--domain-id", type=domain_id, default=None, help=DOMAIN_HELP)
    p_var.add_argument(
        "--out", type=Path, default=None, help="write variants.md, .json here (--graph: the bags)"
    )
    p_var.set_defaults(func=cmd_variants)
    p_camp = sub.add_parser(
        "campaign", help="a grid of cells on Dask (embedded cluster or --scheduler), resumable"
    )
    p_camp.add_argument("campaign", help="campaign file (config/campaigns/*.yaml)")
    p_camp.add_argument("--scheduler", default=None, help="tcp://HOST:8786 of a Dask cluster")
    p_camp.add_argument(
        "--dashboard",
        type=_dashboard,
        default="127.0.0.1:0",
        metavar="HOST:PORT",
        help="the embedded cluster's dashboard (default 127.0.0.1:0: loopback, a free port; "
        "none: no dashboard); the cluster itself listens on 127.0.0.1 only",
    )
    p_camp.add_argument(
        "--workers", type=int, default=None, help="embedded workers (default: cores)"
    )
    p_camp.add_argument("--out", type=Path, default=None, help="default runs/campaigns/<name>")
    p_camp.add_argument(
        "--graph", default=None, help="re-run CELL (index or key) through the graph"
    )
    p_camp.add_argument(
        "--batch",
        type=int,
        default=16,
        help="cells of a group (alike but the seed) per ensemble task (default 16; 1: one by one)",
    )
    p_camp.add_argument("--domain-id", type=domain_id, default=None, help=DOMAIN_HELP)
    p_camp.add_argument(
        "--connect-timeout", type=float, default=10.0, help="to reach --scheduler [s]"
    )
    p_camp.set_defaults(func=cmd_campaign)
    p_cap = sub.add_parser(
        "capability", help="DP capability polar plot: wind speed held per direction, per law"
    )
    p_cap.add_argument("scenario", help="the vessel, sensors, limits (e.g. sea_moderate.yaml)")
    p_cap.add_argument("--law", action="append", default=None, help="a baselines row; repeatable")
    p_cap.add_argument("--step-deg", type=float, default=15.0, help="direction step [deg]")
    p_cap.add_argument("--max-wind", type=float, default=30.0, help="[m/s] full scale")
    p_cap.add_argument("--steps", type=int, default=6, help="bisection steps")
    p_cap.add_argument("--duration", type=float, default=60.0, help="per run [s] model scale")
    p_cap.add_argument("--rate-hz", type=float, default=20.0, help="sample rate of each run [Hz]")
    p_cap.add_argument("--position-m", type=float, default=0.05, help="tolerance, model scale")
    p_cap.add_argument("--heading-deg", type=float, default=3.0, help="heading tolerance [deg]")
    p_cap.add_argument(
        "--settle-s", type=float, default=10.0, help="the tolerances apply after this [s]"
    )
    p_cap.add_argument(
        "--workers", type=int, default=None, help="embedded Dask workers (default: cores)"
    )
    p_cap.add_argument("--scheduler", default=None, help="tcp://HOST:8786 of a Dask cluster")
    p_cap.add_argument(
        "--dashboard",
        type=_dashboard,
        default="127.0.0.1:0",
        metavar="HOST:PORT",
        help="the embedded cluster's dashboard (default 127.0.0.1:0: loopback, a free port; "
        "none: no dashboard); the cluster itself listens on 127.0.0.1 only",
    )
    p_cap.add_argument(
        "--connect-timeout", type=float, default=10.0, help="to reach --scheduler [s]"
    )
    p_cap.add_argument(
        "--out", type=Path, default=None, help="capability.png, .md, .json (default runs/...)"
    )
    p_cap.set_defaults(func=cmd_capability)
    p_base = sub.add_parser(
        "baselines",
        help="backstepping+observer / without wave filter / without observer / PID on a scenario",
    )
    p_base.add_argument("scenario", help=SCENARIO_HELP)
    p_base.add_argument(
        "--runs",
        default="simulate",
        help="comma-separated: simulate, lockstep, realtime (default: simulate)",
    )
    p_base.add_argument(
        "--laws", default=None, help="comma-separated subset of the rows (default: all)"
    )
    p_base.add_argument("--rate-hz", type=float, default=None, help="override rate_hz [Hz]")
    p_base.add_argument("--duration", type=float, default=None, help="override duration_s [s]")
    p_base.add_argument("--domain-id", type=domain_id, default=None, help=DOMAIN_HELP)
    p_base.add_argument("--rt-priority", type=int, default=0, help="SCHED_FIFO priority (realtime)")
    p_base.add_argument("--out", type=Path, default=None, help="write the table and the runs here")
    p_base.set_defaults(func=cmd_baselines)
    p_ens = sub.add_parser(
        "bench-ensemble",
        help="vessel-steps/s of the single loop and of the ensemble loop (N vessels at once)",
    )
    p_ens.add_argument(
        "scenario",
        nargs="*",
        default=["config/scenarios/paper.yaml", "config/scenarios/sea_moderate.yaml"],
        help="scenario YAMLs (default: paper and sea_moderate)",
    )
    p_ens.add_argument("--sizes", default="1,16,256", help="batch sizes (default 1,16,256)")
    p_ens.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    p_ens.add_argument("--no-breakdown", action="store_true", help="skip the profile")
    p_ens.add_argument("--json", type=Path, default=None, help="write the figures as JSON")
    p_ens.set_defaults(func=cmd_bench_ensemble)
    p_bench = sub.add_parser(
        "bench",
        help="the graph against the middleware: in-process, a bare chain per executor, lockstep "
        "with and without recording, realtime at 50/100/200 Hz (table, --json)",
    )
    p_bench.add_argument(
        "scenario", nargs="?", default="config/scenarios/paper.yaml", help="default: paper"
    )
    p_bench.add_argument("--quick", action="store_true", help="500 steps, 5 s realtime runs")
    p_bench.add_argument("--json", action="store_true", help="print JSON instead of the table")
    p_bench.add_argument("--out", type=Path, default=None, help="write bench.md and bench.json")
    p_bench.add_argument("--domain-id", type=domain_id, default=None, help="ROS_DOMAIN_ID")
    p_bench.add_argument(
        "--rt-priority", type=int, default=10, help="realtime runs: SCHED_FIFO as `run` (0: off)"
    )
    p_bench.add_argument(
        "--profile",
        type=Path,
        default=None,
        metavar="DIR",
        help="also a lockstep run whose nodes write their CPU time per step into DIR",
    )
    p_bench.add_argument(
        "--cprofile", action="store_true", help="with --profile: cProfile data too (<node>.prof)"
    )
    p_bench.add_argument(
        "--links",
        action="store_true",
        help="instead: the link table of --split netns (delay 0/2/10 ms, jitter 1 ms, loss "
        "0/1/5 %%, reliable and best-effort sensor path; needs root)",
    )
    p_bench.add_argument(
        "--duration", type=float, default=20.0, help="--links: seconds per run (default 20)"
    )
    p_bench.add_argument(
        "--rate", type=float, default=50.0, help="--links: sample rate [Hz] (default 50)"
    )
    p_bench.set_defaults(func=cmd_bench)
    p_key = sub.add_parser(
        "keystore",
        help="a DDS-Security keystore (CA, enclaves /dp_hil and /dp_hil/monitor) made by openssl",
    )
    p_key.add_argument("directory", type=Path, help="new directory for the keystore")
    p_key.set_defaults(func=cmd_keystore)
    p_par = sub.add_parser("params", help="write the nodes' --params-file for a scenario")
    p_par.add_argument("scenario", help=SCENARIO_HELP)
    p_par.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="realtime",
        help="realtime (default) or lockstep (the nodes get use_sim_time)",
    )
    p_par.add_argument("--namespace", default="/**", help="node namespace pattern (default /**)")
    p_par.add_argument(
        "--duration",
        type=float,
        default=None,
        help="run length [s] (default the scenario's); 0: the plant steps until stopped",
    )
    p_par.add_argument("--rate-hz", type=float, default=None, help="override rate_hz [Hz]")
    p_par.add_argument("--out", type=Path, default=None, help="file to write (default stdout)")
    p_par.set_defaults(func=cmd_params)
    _described(sub)
    return parser


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("dp_hil")
    except PackageNotFoundError:  # run from a source tree that is not installed
        return "(not installed)"


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ValueError as exc:
        print(f"dp-hil {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a wrong path, a directory where a file goes, no permission
        where = exc.filename if exc.filename is not None else ""
        reason = exc.strerror or type(exc).__name__
        print(f"dp-hil {args.command}: error: {where}: {reason}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:  # `pip install .` without ROS: simulate works, not this
        top = (exc.name or "").split(".")[0]
        if top not in ROS_MODULES and not top.endswith(("_msgs", "_interfaces")):
            raise
        print(
            f"dp-hil {args.command}: error: needs ROS 2 Jazzy ({top} is not installed): "
            "`pip install dp_hil[ros]` (the Jazzy wheels), or source a ROS 2 Jazzy install",
            file=sys.stderr,
        )
        return 2


ROS_MODULES = ("rclpy", "rosidl_runtime_py", "rpyutils", "ament_index_python")


if __name__ == "__main__":
    sys.exit(main())
