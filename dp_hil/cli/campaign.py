"""`dp-hil campaign`: a grid of cells (seeds, seas, laws, limits) on Dask, resumable; one cell
again through the node graph with --graph."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dp_common.choices import Mode
from dp_hil.cli import options
from dp_hil.cli.common import interruptible

NAME = "campaign"
HELP = "a grid of cells on Dask (embedded cluster or --scheduler), resumable"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("campaign", help="campaign file (config/campaigns/*.yaml)")
    options.dask(p)
    options.output(p, "default runs/campaigns/<name>")
    p.add_argument("--graph", default=None, help="re-run CELL (index or key) through the graph")
    p.add_argument("--rerun", default=None, metavar="CELL",
                   help="make the stored CELL (index or key prefix) again from its own record "
                   "(its parameters, not the campaign file) and compare, as `dp-hil rerun` "
                   "does")  # fmt: skip
    p.add_argument(
        "--batch", type=options.count(1), default=16,
        help="cells of a group (alike but the seed) per ensemble task (default 16; 1: one by one)",
    )  # fmt: skip
    options.domain(p)


def main(args: argparse.Namespace) -> int:
    from dp_hil.campaign.spec import load_campaign

    campaign = load_campaign(args.campaign)
    out = args.out or Path("runs") / "campaigns" / campaign.name
    if args.graph is not None:
        return _graph_cell(args, campaign, out)
    if args.rerun is not None:
        return _rerun_cell(args, campaign, out)
    outcome = _run_interruptible(args, campaign, out)
    if outcome is None:
        return 130
    return _summarise(campaign, outcome, out)


def _run_interruptible(args: argparse.Namespace, campaign: Any, out: Path) -> Any:
    """SIGINT and SIGTERM end the campaign cleanly (workers closed, stored cells kept), also
    where the shell started it with SIGINT ignored (a background job); None when interrupted."""
    from dp_hil.campaign.runner import run_campaign

    try:
        with interruptible():
            return run_campaign(
                campaign, out, args.scheduler, args.workers, timeout_s=args.connect_timeout,
                batch=args.batch, dashboard=args.dashboard,
            )  # fmt: skip
    except KeyboardInterrupt:
        stored = len(list((out / "cells").glob("*.json"))) if (out / "cells").exists() else 0
        print(
            f"\ncampaign interrupted: {stored} of {len(campaign.cells)} cells stored in {out}; "
            "the same command resumes with the rest",
            file=sys.stderr,
        )
        return None


def _summarise(campaign: Any, outcome: Any, out: Path) -> int:
    from dp_hil.campaign.summary import box_plots, groups, markdown, write_csv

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


def _pick_cell(campaign: Any, which: str) -> Any:
    if which.isdigit() and int(which) < len(campaign.cells):
        return campaign.cells[int(which)]
    found = [c for c in campaign.cells if c.key.startswith(which)]
    if len(found) != 1:
        raise ValueError(
            f"{which}: give a cell index 0..{len(campaign.cells) - 1} or a unique key "
            f"prefix ({len(found)} cells match)"
        )
    return found[0]


def _rerun_cell(args: argparse.Namespace, campaign: Any, out: Path) -> int:
    """A stored cell made again from its record: by index (today's grid) or by the key it was
    stored under (a record from older code keeps its old key)."""
    from dp_hil.campaign.runner import cell_path
    from dp_hil.cli import rerun

    which = str(args.rerun)
    if which.isdigit() and int(which) < len(campaign.cells):
        paths = [cell_path(out, campaign.cells[int(which)].key)]
    else:
        paths = sorted((out / "cells").glob(f"{which}*.json"))
    if len(paths) != 1 or not paths[0].exists():
        raise ValueError(
            f"--rerun {which}: no one stored cell in {out / 'cells'} by that index or key "
            f"prefix ({len(paths) if paths and paths[0].exists() else 0} match)"
        )
    again = argparse.Namespace(artefact=paths[0], graph=False, mode="lockstep", tolerance=None,
                               domain_id=args.domain_id, out=None)  # fmt: skip
    return rerun.main(again)


def _graph_cell(args: argparse.Namespace, campaign: Any, out: Path) -> int:
    """One cell through the node graph (lockstep) against its in-process result."""
    from dp_hil.campaign.runner import load_stored
    from dp_hil.graph.launcher import run_graph
    from dp_hil.scenario.scenario import scenario_from_params
    from dp_hil.sim.closed_loop import simulate

    cell = _pick_cell(campaign, args.graph)
    scn = scenario_from_params(cell.data["name"], cell.params)
    result = run_graph(scn, Mode.LOCKSTEP, out / "graph" / cell.key[:12], args.domain_id)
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
