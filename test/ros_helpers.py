"""Helpers for node tests: a private rclpy context and spinning until something happens."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.signals import SignalHandlerOptions


@contextmanager
def private_context(domain_id: int) -> Iterator[Context]:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def spin_until(
    executor: SingleThreadedExecutor, done: Callable[[], bool], timeout_s: float = 10.0
) -> bool:
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.02)
    return True


def bring_up(executor: SingleThreadedExecutor, node: Any) -> None:
    """configure, then activate once the node's endpoints are matched (as a manager does)."""
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert node.lifecycle_state() == "inactive"
    assert spin_until(executor, lambda: node.trigger_activate() == TransitionCallbackReturn.SUCCESS)
    assert node.lifecycle_state() == "active"
