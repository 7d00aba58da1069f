"""A node process: rclpy without its signal handlers, the executor, spinning until a stop
request, profiling figures and a clean exit.

Shutdown: rclpy's own signal handlers end busy nodes with tracebacks, so a process installs
its own SIGINT/SIGTERM handlers that set a flag (StopFlag), and spins with spin_once.

Executor ($DP_HIL_EXECUTOR, `dp-hil run --executor`): "events" (default), rclpy's
experimental EventsExecutor, which dispatches from the middleware's callbacks instead of
rebuilding a wait set each spin; "single", the SingleThreadedExecutor. Never the
multi-threaded one: it lost messages on a 2-core machine (docs/performance.md has both
figures). The pinned EventsExecutor cannot call a (msg, info) subscription callback
("SystemError: null argument to internal routine"), so no node uses one.

Profiling ($DP_HIL_PROFILE_DIR): at exit the process writes <node>.usage.json there (CPU
seconds and context switches since it began to spin); with $DP_HIL_CPROFILE=1 it also runs
under cProfile and writes <node>.prof (`dp-hil bench --profile DIR`).
"""

from __future__ import annotations

import cProfile
import gc
import itertools
import json
import os
import resource
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

# np.percentile (in the nodes' reports) imports numpy.ma on its first call: 19 ms, a missed
# deadline in a running 200 Hz loop; imported here, it is paid at the process's start
import numpy.ma  # noqa: F401
import rclpy
import yaml
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from dp_common.params import EXECUTORS, EXIT_BAD_PARAMETER
from dp_hil.ros.node import DpNode

UNCONFIGURED_HINT_S = 5.0  # a node still unconfigured this long after start says how to proceed
RT_PRIORITY_ENV = "DP_HIL_RT_PRIORITY"
EXECUTOR_ENV = "DP_HIL_EXECUTOR"
PROFILE_DIR_ENV = "DP_HIL_PROFILE_DIR"
CPROFILE_ENV = "DP_HIL_CPROFILE"


def apply_rt_priority() -> str:
    """SCHED_FIFO at $DP_HIL_RT_PRIORITY (set by `dp-hil run --mode realtime`), if allowed.

    The nodes are event-driven (they sleep in spin_once), so a real-time class only shortens
    their wake-up latency; without the privilege the node runs normally. Returns the line to
    log once the node exists ("" when no class was asked for).
    """
    value = os.environ.get(RT_PRIORITY_ENV, "")
    if not value or value == "0":
        return ""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(value)))
    except (OSError, ValueError) as exc:
        return f"real-time scheduling not available ({exc}); running with normal priority"
    return f"real-time scheduling: SCHED_FIFO priority {value} (every thread of the process)"


class StopFlag:
    """SIGINT/SIGTERM set `requested` (instead of rclpy's handlers, which end busy nodes with
    tracebacks); as a context manager it restores the previous handlers on exit."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: dict[int, Any] = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.requested = True

    def __enter__(self) -> StopFlag:
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def init_process(args: Sequence[str] | None) -> StopFlag:
    """rclpy for a node process (its --ros-args), without rclpy's signal handlers."""
    rclpy.init(
        args=None if args is None else list(args), signal_handler_options=SignalHandlerOptions.NO
    )
    return StopFlag()


def params_file_problem(args: Sequence[str]) -> str:
    """Why a --params-file of args is not a readable YAML file ("" if none is, or all are)."""
    for flag, path in itertools.pairwise(args):
        if flag != "--params-file":
            continue
        try:
            yaml.safe_load(Path(path).read_text())
        except OSError as exc:
            return f"--params-file {path}: {exc.strerror}"
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f"line {mark.line + 1}: " if mark is not None else ""
            problem = getattr(exc, "problem", None) or type(exc).__name__
            return f"--params-file {path}: not valid YAML ({where}{problem})"
    return ""


def make_executor(kind: str | None = None, context: Any = None) -> Executor:
    """The executor named by kind (default: $DP_HIL_EXECUTOR, else "events")."""
    kind = kind or os.environ.get(EXECUTOR_ENV) or EXECUTORS[0]
    if kind not in EXECUTORS:
        raise ValueError(f"executor must be one of {list(EXECUTORS)}, got {kind!r}")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def _refused(what: str, reason: str) -> int:
    print(f"[dp_hil] invalid {what}: {reason}", file=sys.stderr, flush=True)
    return EXIT_BAD_PARAMETER


def _start(
    factory: Callable[[], DpNode[Any]], args: Sequence[str] | None
) -> tuple[DpNode[Any], StopFlag, Executor] | int:
    """rclpy, the node and its executor; an exit code when the arguments, a parameter or
    $DP_HIL_EXECUTOR are wrong (the process then ends with nothing left behind)."""
    # before rclpy.init: the middleware's threads (receive, event, asynchronous publishing)
    # inherit the class, so none of them waits behind the recorder or the launcher
    rt_note = apply_rt_priority()
    bad_file = params_file_problem(sys.argv[1:] if args is None else args)
    if bad_file:  # rcl would print its own parse error first, then fail
        return _refused("arguments", bad_file)
    try:
        stop = init_process(args)
    except RuntimeError as exc:  # rcl's RCLError, e.g. a --params-file that is not YAML
        reason = str(exc).split(", at /")[0].removeprefix("failed to initialize rcl: ")
        return _refused("arguments", reason)
    try:
        node = factory()
    except (ValueError, TypeError, ParameterException) as exc:
        rclpy.try_shutdown()
        return _refused("parameter", str(exc))
    if rt_note:
        node.log.info(rt_note)
    try:
        executor = make_executor()
    except ValueError as exc:
        node.destroy_node()  # type: ignore[no-untyped-call]
        rclpy.try_shutdown()
        return _refused(f"${EXECUTOR_ENV}", str(exc))
    executor.add_node(node)
    return node, stop, executor


def _spin(node: DpNode[Any], stop: StopFlag, executor: Executor) -> None:
    """Until a stop request, or the node is finalized; a node left unconfigured says once how
    to bring it up."""
    hint_at = time.monotonic() + UNCONFIGURED_HINT_S
    while not stop.requested and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
        if node.lifecycle_state() == "finalized":
            node.log.info("finalized (shutdown transition): the process ends")
            break
        if hint_at and time.monotonic() > hint_at:
            hint_at = 0.0
            if node.lifecycle_state() == "unconfigured":
                name = node.get_fully_qualified_name()
                node.log.info(
                    f"{name} is a managed node, still unconfigured: `ros2 run dp_hil "
                    f"lifecycle_manager` (same namespace) brings the graph up, or `ros2 "
                    f"lifecycle set {name} configure` then `activate`"
                )
    node.drain(executor)


def _write_usage(directory: Path, name: str, before: resource.struct_rusage) -> None:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    (directory / f"{name}.usage.json").write_text(
        json.dumps(
            {
                "cpu_user_s": usage.ru_utime - before.ru_utime,
                "cpu_system_s": usage.ru_stime - before.ru_stime,
                "voluntary_switches": usage.ru_nvcsw - before.ru_nvcsw,
                "involuntary_switches": usage.ru_nivcsw - before.ru_nivcsw,
            }
        )
    )


def run_node(factory: Callable[[], DpNode[Any]], args: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node, spin until SIGINT/SIGTERM; exit code 2 on bad parameters."""
    started = _start(factory, args)
    if isinstance(started, int):
        return started
    node, stop, executor = started
    # Objects built at start-up live for the whole run: keep the collector from walking them
    # again and again in the control loop (collections of a big heap cost milliseconds).
    gc.collect()
    gc.freeze()
    profile_dir = os.environ.get(PROFILE_DIR_ENV, "")
    profiler = cProfile.Profile() if profile_dir and os.environ.get(CPROFILE_ENV) else None
    before = resource.getrusage(resource.RUSAGE_SELF)  # start-up excluded from the figures
    if profiler is not None:
        profiler.enable()
    try:
        _spin(node, stop, executor)
    finally:
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(str(Path(profile_dir) / f"{node.get_name()}.prof"))
        if profile_dir:
            _write_usage(Path(profile_dir), node.get_name(), before)
        node.finish()  # also after an exception: the recorder must close its bag
        executor.remove_node(node)
        node.destroy_node()  # type: ignore[no-untyped-call]
        rclpy.try_shutdown()
    # Everything is closed and DDS has said goodbye. Leave now: the interpreter's teardown would
    # free rclpy's remaining C++ objects (the lifecycle state machine among them) in an
    # arbitrary order, and once in many hundred exits that aborted a process here (glibc
    # "malloc_consolidate(): unaligned fastbin chunk detected") after a complete run.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def run_unmanaged(
    name: str, make: Callable[[], Any], args: Sequence[str] | None, in_loop: bool = False
) -> int:
    """The main of a node beside the graph that is not managed (it works from its start):
    built by make() (a ValueError: one line, exit 2), spun until SIGINT/SIGTERM on a
    single-threaded executor (in_loop, a node the samples pass through: the loop's executor,
    make_executor), then closed (its close(), if it has one) and destroyed."""
    from rclpy.executors import SingleThreadedExecutor

    from dp_common.params import EXIT_BAD_PARAMETER

    stop = init_process(args)
    try:
        node = make()
    except ValueError as exc:
        print(f"[dp_hil] {name}: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETER
    executor = make_executor() if in_loop else SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        if hasattr(node, "close"):
            node.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
