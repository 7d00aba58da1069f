"""Every test here starts real node processes over DDS: marked `graph` (deselect with
`-m "not graph"`)."""

import pytest


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if "/test/graph/" in str(item.path):
            item.add_marker(pytest.mark.graph)
