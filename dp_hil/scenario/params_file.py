"""ROS parameter files (`--params-file`): per-node parameter values as rcl reads them."""

from __future__ import annotations

from enum import StrEnum
from typing import Any

import yaml


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's params-file parser refuses YAML aliases, which shared lists would produce; a named
    choice (a StrEnum) is written as its plain string."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


_NoAliasDumper.add_multi_representer(
    StrEnum, lambda dumper, data: dumper.represent_str(str(data.value))
)


def params_yaml(data: dict[str, Any]) -> str:
    return yaml.dump(data, Dumper=_NoAliasDumper, sort_keys=False, default_flow_style=None)


def params_file_data(
    params_by_node: dict[str, dict[str, Any]],
    namespace: str = "/**",
    use_sim_time: bool = False,
    sample_clock: bool = False,
) -> dict[str, Any]:
    """`--params-file` content: one `<namespace>/<node>: ros__parameters:` section per node.
    sample_clock: the nodes take their time from the samples, not from /clock
    (dp_hil.ros.node; excludes use_sim_time)."""
    if use_sim_time and sample_clock:
        raise ValueError("use_sim_time and sample_clock exclude each other")
    ns = namespace.rstrip("/")
    clock = {"sample_clock": True} if sample_clock else {}
    return {
        f"{ns}/{node}": {"ros__parameters": {**values, "use_sim_time": use_sim_time, **clock}}
        for node, values in params_by_node.items()
    }
