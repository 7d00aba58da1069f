"""The graph's roles as data: which processes a dp_hil graph has, what each runs, which host of a
split it lives on, whether it is managed, respawned after a crash, and when it is activated.
The launcher, `lifecycle_manager`, the launch file, the two-host split and the bare benchmark
chain all read this table (the topic table, `topics.py`, says what they exchange).

ROS-free and import-light: module paths and contract locations are strings.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from enum import StrEnum
from typing import Any


class Host(StrEnum):
    """The two hosts of a HIL rig (`dp-hil run --split netns`)."""

    VESSEL = "vessel"
    CONTROL = "control"


@dataclass(frozen=True)
class Role:
    """One process of the graph.

    name: the node name (and `ros2 run dp_hil <name>` executable); module: `python -m` runs
    it; contract: "module:NAME" of its parameter contract (None: parameters of its own);
    host: the host of a split it runs on; managed: a lifecycle node the manager brings up;
    loop: one of the four nodes of the sample chain; respawnable: restarted when it exits
    during a run (the plant holds the vessel's state, the recorder the bag: those end the run
    instead); rank: activation order (low first; the plant, the clock, last), None when not
    managed.
    """

    name: str
    module: str
    contract: str | None
    host: Host
    managed: bool
    loop: bool
    respawnable: bool
    rank: int | None

    def load_contract(self) -> Any:
        if self.contract is None:
            raise ValueError(f"{self.name} has no parameter contract")
        module, attribute = self.contract.split(":")
        return getattr(importlib.import_module(module), attribute)


ROLES: tuple[Role, ...] = (
    Role("plant", "dp_plant.plant_node", "dp_plant.params:PLANT", Host.VESSEL, True, True,
         False, 5),
    Role("observer", "dp_observer.observer_node", "dp_observer.params:OBSERVER", Host.CONTROL,
         True, True, True, 1),
    Role("controller", "dp_control.controller_node", "dp_control.params:CONTROLLER",
         Host.CONTROL, True, True, True, 2),
    Role("allocator", "dp_allocation.allocator_node", "dp_allocation.params:ALLOCATOR",
         Host.CONTROL, True, True, True, 3),
    Role("recorder", "dp_hil.bag.recorder_node", "dp_hil.bag.params:RECORDER", Host.CONTROL,
         True, False, False, 4),
    Role("foxglove", "dp_hil.viz.foxglove_node", None, Host.CONTROL, False, False, False, None),
    Role("nmea", "dp_plant.nmea_node", None, Host.VESSEL, False, False, False, None),
    Role("consequence", "dp_allocation.consequence_node", None, Host.CONTROL, False, False,
         False, None),
    Role("sensor_input", "dp_observer.input_node", None, Host.CONTROL, False, False, False,
         None),
    Role("commands_udp", "dp_plant.command_udp_node", None, Host.VESSEL, False, False, False,
         None),
    Role("lifecycle_manager", "dp_hil.graph.lifecycle", None, Host.CONTROL, False, False, False,
         None),
)  # fmt: skip
BY_ROLE = {r.name: r for r in ROLES}
LOOP = tuple(r.name for r in ROLES if r.loop)  # plant, observer, controller, allocator
CONTROL_SIDE = tuple(r.name for r in ROLES if r.loop and r.host == Host.CONTROL)
RESPAWNABLE = tuple(r.name for r in ROLES if r.respawnable)
# the order the manager activates managed nodes in: the control side, the recorder, the plant
ACTIVATION_ORDER = tuple(
    r.name for r in sorted((r for r in ROLES if r.rank is not None), key=lambda r: r.rank or 0)
)
LAUNCHER = "dp_hil_launcher"  # the launcher's own node (dp-hil run), the graph's manager
MANAGERS = (LAUNCHER, "lifecycle_manager")  # the nodes that may manage a graph's lifecycle


def host_of(name: str) -> Host:
    """The host a process runs on (anything not in the roster: the control side)."""
    role = BY_ROLE.get(name)
    return role.host if role is not None else Host.CONTROL


def module_of(name: str) -> str:
    return BY_ROLE[name].module
