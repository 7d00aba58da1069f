"""Native ROS 2 Jazzy: `ros2 launch dp_hil dp_hil.launch.py [ARG:=VALUE ...]`.

Arguments (`ros2 launch dp_hil dp_hil.launch.py --show-args`):
  namespace:=cs2        the vessel's namespace; topics are /<namespace>/state/pose, ...
  params_file:=PATH     ROS parameter file (default the package's config/dp_hil.params.yaml:
                        the paper scenario in realtime, holding position until stopped)
  record:=false         true: also run the recorder; the plant starts only when the recorder
                        reads every topic it publishes (plant parameter wait_for_recorder)
  bag:=PATH             the bag directory to create (default dp_hil_<date>-<time> in the
                        working directory, new per launch); a recorder that cannot create it
                        ends the launch
  foxglove:=false       true: also serve the Foxglove live view (dp_hil.viz.foxglove_node;
                        needs foxglove-sdk) on ws://127.0.0.1:<foxglove_port>
  foxglove_port:=8765
  nmea:=false           true: also send the vessel's sensors as NMEA 0183 over UDP to
                        127.0.0.1:<nmea_port> (dp_plant/nmea_node.py; a DP computer, gpsd)
  nmea_port:=10110
  rt_priority:=auto     SCHED_FIFO priority of the four nodes: auto = 10 in realtime (as
                        `dp-hil run`; a `ros2` command starting beside them on a small machine
                        no longer stalls the loop), 0 in lockstep; 0 = normal scheduling
  on_departure:=restore a node that leaves active without lifecycle_manager asking (anyone's
                        `ros2 lifecycle set`): restore it, or report (an ERROR only: e.g. to
                        pause the plant by hand with `ros2 lifecycle set /cs2/plant deactivate`)

Starts the same four node executables as `dp-hil run`, with the same parameter file the
launcher would write for the paper scenario (`dp-hil params config/scenarios/paper.yaml
--duration 0`), and `lifecycle_manager`, which brings the managed nodes up as the launcher does:
configure all, activate the control side, the recorder, then the plant (each activation waits
until the node's endpoints are matched). `ros2 lifecycle get/set` work on every node. For
another scenario: `dp-hil params SCENARIO --out my.yaml` and pass `params_file:=my.yaml`.
(pip/venv users: `dp-hil run` does the same without `launch`.)

Faults: the control-side nodes (observer, controller, allocator) have `respawn` (after
RESPAWN_DELAY_S, 1 s); lifecycle_manager notices a restarted node
(unconfigured) and configures and activates it again, the rest untouched; meanwhile the
plant's watchdog holds the thrusters at zero. The plant is not respawned (the vessel's state
would start over): when it dies the run is over. Every process gets dp_hil's Fast DDS profile
(quick discovery, a 4 s lease) unless FASTRTPS_DEFAULT_PROFILES_FILE is set.
"""

import os
import time

import yaml
from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.conditions import IfCondition, UnlessCondition
from launch.launch_context import LaunchContext
from launch.launch_description import LaunchDescription
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

import dp_hil.graph
from dp_hil.ros.roster import LOOP, RESPAWNABLE

PACKAGE = "dp_hil"
EXECUTABLES = LOOP  # the roster's: plant, observer, controller, allocator
RECORDER = "recorder"
MANAGER = "lifecycle_manager"
PARAMS_FILE = "dp_hil.params.yaml"
RESPAWNED = RESPAWNABLE  # the control side; the plant is never respawned
RESPAWN_DELAY_S = 1.0
PROFILE = "fastdds_discovery.xml"  # next to dp_hil/graph/launcher.py
RT_PRIORITY_ENV = "DP_HIL_RT_PRIORITY"  # dp_hil.ros.process.apply_rt_priority


def lockstep(params_file: str) -> bool:
    """Whether the params file runs the plant in lockstep (then no real-time class: the nodes
    run flat out and would starve everything else)."""
    with open(params_file) as f:
        data = yaml.safe_load(f) or {}
    return any(
        str(name).rstrip("/").endswith("plant")
        and (section or {}).get("ros__parameters", {}).get("mode") == "lockstep"
        for name, section in data.items()
    )


def _beside(name: str, namespace: LaunchConfiguration, env: dict[str, str]) -> Node:
    """An optional node beside the loop (not managed), started when its argument is true, on
    the port of its <name>_port argument."""
    port = ParameterValue(LaunchConfiguration(f"{name}_port"), value_type=int)
    return Node(
        package=PACKAGE,
        executable=name,
        name=name,
        namespace=namespace,
        parameters=[{"port": port}],
        output="screen",
        additional_env=env,
        condition=IfCondition(LaunchConfiguration(name)),
    )


ARGUMENTS = (  # name, default (None: computed at launch), description
    ("namespace", "cs2", "vessel namespace (topics under it)"),
    ("params_file", None, "ROS parameter file (default: the paper scenario, holding position)"),
    ("record", "false", "true: record a bag; the plant starts when the recorder listens"),
    ("bag", None, "bag directory to create (default: new per launch)"),
    ("foxglove", "false", "true: serve the Foxglove live view"),
    ("foxglove_port", "8765", "its WebSocket port"),
    ("nmea", "false", "true: the sensors as NMEA 0183 (UDP)"),
    ("nmea_port", "10110", "its UDP port"),
    ("rt_priority", "auto", "SCHED_FIFO priority of the four nodes (auto: 10 in realtime, 0 in "
     "lockstep, from the params file; 0: normal scheduling)"),
    ("on_departure", "restore", "a node that leaves active unasked: restore it, or report it only"),
)  # fmt: skip


def _arguments(default_params: str) -> list[DeclareLaunchArgument]:
    defaults = {"params_file": default_params, "bag": time.strftime("dp_hil_%Y_%m_%d-%H_%M_%S")}
    return [
        DeclareLaunchArgument(name, default_value=defaults.get(name, default), description=text)
        for name, default, text in ARGUMENTS
    ]


def _managers(
    namespace: LaunchConfiguration, record: LaunchConfiguration, env: dict[str, str]
) -> list[Node]:
    """lifecycle_manager, bringing up the loop (and the recorder, when it records)."""
    return [
        Node(
            package=PACKAGE,
            executable=MANAGER,
            name=MANAGER,
            namespace=namespace,
            parameters=[
                {
                    "node_names": [*EXECUTABLES, *extra],
                    "on_departure": LaunchConfiguration("on_departure"),
                }
            ],
            output="screen",
            additional_env=env,
            condition=condition,
        )
        for extra, condition in (((), UnlessCondition(record)), ((RECORDER,), IfCondition(record)))
    ]


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory(PACKAGE), "config", PARAMS_FILE)
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    local_dds = {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": os.environ.get(
            "ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"
        ),
        "FASTRTPS_DEFAULT_PROFILES_FILE": os.environ.get(
            "FASTRTPS_DEFAULT_PROFILES_FILE",
            os.path.join(os.path.dirname(dp_hil.graph.__file__), PROFILE),
        ),
    }

    record = LaunchConfiguration("record")
    foxglove, nmea = (_beside(name, namespace, local_dds) for name in ("foxglove", "nmea"))
    waits = {"wait_for_recorder": ParameterValue(record, value_type=bool)}

    def loop_nodes(context: LaunchContext) -> list[Node]:
        """The four nodes; in realtime with SCHED_FIFO (as `dp-hil run`), so a CPU-heavy
        process starting beside them (a `ros2` command on 2 cores) does not stall the loop."""
        chosen = LaunchConfiguration("rt_priority").perform(context)
        rt = chosen if chosen != "auto" else "0" if lockstep(params_file.perform(context)) else "10"
        return [
            Node(
                package=PACKAGE,
                executable=exe,
                name=exe,
                namespace=namespace,
                parameters=[params_file, *([waits] if exe == "plant" else [])],
                output="screen",
                # every dp_hil process keeps DDS on this machine unless the user says otherwise
                additional_env={**local_dds, RT_PRIORITY_ENV: rt},
                respawn=exe in RESPAWNED,
                respawn_delay=RESPAWN_DELAY_S if exe in RESPAWNED else None,
            )
            for exe in EXECUTABLES
        ]

    recorder = Node(
        package=PACKAGE,
        executable=RECORDER,
        name=RECORDER,
        namespace=namespace,
        parameters=[{"output": LaunchConfiguration("bag")}],
        output="screen",
        additional_env=local_dds,
        condition=IfCondition(record),
        on_exit=Shutdown(reason="the recorder exited"),  # a run asked to record is not run bare
    )
    managers = _managers(namespace, record, local_dds)
    return LaunchDescription(
        [
            *_arguments(default_params),
            recorder,
            foxglove,
            nmea,
            OpaqueFunction(function=loop_nodes),
            *managers,
        ]
    )
