"""Options several `dp-hil` commands share: one name, one meaning, one check (a `type=` callable
that names what is wrong), everywhere."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from dp_common.choices import Executor, Mode, values

MAX_DOMAIN_ID = 232  # the largest id whose Fast DDS ports (7400 + 250 id + ...) fit in 16 bits
SCENARIO_HELP = "a scenario file (config/scenarios/*.yaml)"
DEFAULT_DASHBOARD = "127.0.0.1:0"
DEFAULT_RT_PRIORITY = 10  # realtime graph runs: SCHED_FIFO for the loop nodes, as `run`


# --- checks (type= callables) ---------------------------------------------------------------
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


def number(
    low: float | None = None, high: float | None = None, above: bool = False
) -> Callable[[str], float]:
    """A float within [low, high] (above: strictly > low)."""

    def check(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        too_low = low is not None and (value <= low if above else value < low)
        if too_low or (high is not None and value > high) or value != value:
            rule = (">" if above else ">=") + f" {low:g}" if low is not None else ""
            rule += (" and " if rule else "") + (f"<= {high:g}" if high is not None else "")
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text}")
        return value

    return check


def count(low: int = 1) -> Callable[[str], int]:
    """An integer >= low."""

    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value

    return check


def sizes(text: str) -> list[int]:
    """Comma-separated batch sizes >= 1."""
    try:
        out = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        out = []
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(f"comma-separated batch sizes >= 1, got {text!r}")
    return out


def dashboard(text: str) -> str | None:
    """HOST:PORT for a Dask dashboard, or none."""
    if text == "none":
        return None
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT or none, got {text!r}")
    return text


def link_spec(text: str) -> Any:
    from dp_hil.graph.link import LinkSpec

    try:
        return LinkSpec.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def figure_formats(text: str) -> tuple[str, ...]:
    formats = tuple(f.strip() for f in text.split(",") if f.strip())
    unknown = sorted(set(formats) - {"png", "pdf", "svg"})
    if not formats or unknown:
        raise argparse.ArgumentTypeError(
            f"formats are png, pdf, svg (comma-separated), got {text!r}"
        )
    return formats


# --- groups of options ----------------------------------------------------------------------
def scenario(p: argparse.ArgumentParser, help: str = SCENARIO_HELP, **kwargs: Any) -> None:
    p.add_argument("scenario", help=help, **kwargs)


def timing(p: argparse.ArgumentParser, duration_help: str = "override duration_s [s]") -> None:
    p.add_argument("--duration", type=number(0.0), default=None, help=duration_help)
    p.add_argument("--rate-hz", type=number(0.0, above=True), default=None,
                   help="override rate_hz [Hz]")  # fmt: skip


def output(p: argparse.ArgumentParser, help: str = "directory for the artefacts") -> None:
    p.add_argument("--out", type=Path, default=None, help=help)


def json_flag(
    p: argparse.ArgumentParser, help: str = "print the results as JSON on stdout"
) -> None:
    p.add_argument("--json", action="store_true", help=help)


def domain(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--domain-id",
        type=domain_id,
        default=None,
        help=f"ROS_DOMAIN_ID of the processes, 0-{MAX_DOMAIN_ID} (default: $ROS_DOMAIN_ID or 0)",
    )


def mode(p: argparse.ArgumentParser, default: str, help: str) -> None:
    p.add_argument("--mode", choices=values(Mode), default=default, help=help)


def rt_priority(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--rt-priority",
        type=count(0),
        default=DEFAULT_RT_PRIORITY,
        help="realtime runs: SCHED_FIFO priority of the loop nodes (default "
        f"{DEFAULT_RT_PRIORITY}; 0 = normal scheduling; without CAP_SYS_NICE the nodes warn "
        "and run normally)",
    )


def executor(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--executor",
        choices=values(Executor),
        default=None,
        help="the nodes' rclpy executor: events (default; rclpy.experimental.EventsExecutor) "
        "or single (SingleThreadedExecutor); docs/performance.md compares them",
    )


def dask(p: argparse.ArgumentParser) -> None:
    """Where the work runs: an embedded cluster on this machine, or a Dask scheduler."""
    p.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of a Dask cluster")
    p.add_argument(
        "--workers", type=count(1), default=None, help="embedded workers (default: one per core)"
    )
    p.add_argument(
        "--dashboard",
        type=dashboard,
        default=DEFAULT_DASHBOARD,
        metavar="HOST:PORT",
        help="the embedded cluster's dashboard (default 127.0.0.1:0: loopback, a free port; "
        "none: no dashboard); the cluster itself listens on 127.0.0.1 only",
    )
    p.add_argument(
        "--connect-timeout", type=number(0.0, above=True), default=10.0,
        help="to reach --scheduler [s]",
    )  # fmt: skip


def laws(p: argparse.ArgumentParser, default_help: str) -> None:
    """--law, repeatable: rows of dp_hil.analysis.baselines.LAWS."""
    p.add_argument(
        "--law",
        action="append",
        default=None,
        type=law_name,
        help=f"a law (a baselines row), repeatable; {default_help}",
    )


def law_name(text: str) -> str:
    from dp_hil.analysis.baselines import LAWS

    if text not in LAWS:
        raise argparse.ArgumentTypeError(f"unknown law {text!r}; laws: {list(LAWS)}")
    return text


def figures(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--format",
        type=figure_formats,
        default=("png",),
        metavar="FMT[,FMT]",
        help="figure formats, any of png, pdf, svg (e.g. png,pdf; default png)",
    )
    p.add_argument("--dpi", type=count(1), default=150, help="raster resolution (default 150)")


def figure_style(args: argparse.Namespace) -> Any:
    """The figures' FigureStyle from --format and --dpi."""
    from dp_hil.analysis.figures import FigureStyle

    return FigureStyle(formats=tuple(args.format), dpi=args.dpi)


# --- output helpers -------------------------------------------------------------------------
def report(name: str, metrics: dict[str, Any], as_json: bool) -> None:
    """Human summary (stderr when JSON goes to stdout) and the metrics JSON."""
    from dp_hil.sim.metrics import summary_lines

    stream = sys.stderr if as_json else sys.stdout
    for line in summary_lines(name, metrics):
        print(line, file=stream)
    if as_json:
        print(json.dumps(metrics, indent=2))
