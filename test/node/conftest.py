"""The node tests' rclpy: a private context on this run's domain and a single-threaded
executor, per test."""

from collections.abc import Iterator
from typing import Any

import pytest
from rclpy.executors import SingleThreadedExecutor

from test.ros_helpers import private_context


@pytest.fixture
def ros(domain_id: int) -> Iterator[tuple[Any, SingleThreadedExecutor]]:
    with private_context(domain_id) as ctx:
        executor = SingleThreadedExecutor(context=ctx)
        yield ctx, executor
        executor.shutdown()
