"""The 3-D scene of the Foxglove view, ROS-free: frames, vessel outline, setpoint, track, thrust.

Frames: `world_enu` is the root a 3-D panel displays (x east, y north, z up, so the picture is
not mirrored), `world_ned` its child (x north, y east, z down: the graph's world frame),
`base_link_frd` the vessel (x forward, y starboard, z down) at the vessel's pose in world_ned.
Everything else is drawn in the frame it is stated in: the outline and the thrust arrows in
base_link_frd, the setpoint and the track in world_ned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from foxglove.messages import (
    ArrowPrimitive,
    Color,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)

from dp_common.thrusters import Thruster

ROOT_FRAME = "world_enu"
WORLD_FRAME = "world_ned"
BODY_FRAME = "base_link_frd"
# NED -> ENU: a half turn about (1, 1, 0)/sqrt(2): x_enu = y_ned, y_enu = x_ned, z_enu = -z_ned
NED_IN_ENU = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)  # (x, y, z, w)
# CyberShip II: 1.255 m long, 0.29 m beam; a hull outline in base_link_frd [m]
LENGTH_M, BEAM_M = 1.255, 0.29
HULL = (
    (0.63, 0.0),
    (0.45, 0.145),
    (-0.63, 0.145),
    (-0.63, -0.145),
    (0.45, -0.145),
    (0.63, 0.0),
)
ARROW_M_PER_N = 0.05  # thrust arrow length per newton
ARROW_MAX_M = 1.0
VESSEL = Color(r=0.1, g=0.45, b=0.85, a=1.0)
SETPOINT = Color(r=0.9, g=0.35, b=0.1, a=1.0)
TRACK = Color(r=0.1, g=0.45, b=0.85, a=0.6)
THRUST = Color(r=0.2, g=0.7, b=0.3, a=1.0)


def timestamp(ns: int) -> Timestamp:
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def yaw(psi: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by psi about z (z down in NED: psi from north, clockwise
    seen from above)."""
    return (0.0, 0.0, math.sin(psi / 2.0), math.cos(psi / 2.0))


def quaternion(xyzw: tuple[float, float, float, float]) -> Quaternion:
    x, y, z, w = xyzw
    return Quaternion(x=x, y=y, z=z, w=w)


def yaw_quaternion(psi: float) -> Quaternion:
    return quaternion(yaw(psi))


def transforms(stamp_ns: int, eta: Sequence[float]) -> FrameTransforms:
    """world_enu -> world_ned (fixed) and world_ned -> base_link_frd (the vessel at eta)."""
    t = timestamp(stamp_ns)
    return FrameTransforms(
        transforms=[
            FrameTransform(
                timestamp=t,
                parent_frame_id=ROOT_FRAME,
                child_frame_id=WORLD_FRAME,
                translation=Vector3(x=0.0, y=0.0, z=0.0),
                rotation=quaternion(NED_IN_ENU),
            ),
            FrameTransform(
                timestamp=t,
                parent_frame_id=WORLD_FRAME,
                child_frame_id=BODY_FRAME,
                translation=Vector3(x=float(eta[0]), y=float(eta[1]), z=0.0),
                rotation=yaw_quaternion(float(eta[2])),
            ),
        ]
    )


def _outline(pose: Pose, color: Color, thickness: float) -> LinePrimitive:
    return LinePrimitive(
        type=LinePrimitiveLineType.LineStrip,
        pose=pose,
        thickness=thickness,
        scale_invariant=True,
        points=[Point3(x=x, y=y, z=0.0) for x, y in HULL],
        color=color,
    )


def _identity() -> Pose:
    return Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=yaw_quaternion(0.0))


def arrow_heading(thruster: Thruster, thrust_n: float, angle: float | None = None) -> float:
    """The direction [rad, body] of the force a thruster gives the hull: its angle (an azimuth's
    as commanded; a fixed one's line: surge +x, sway +y), turned by pi when it pushes astern."""
    heading = thruster.line if angle is None else angle
    return heading + math.pi if thrust_n < 0.0 else heading


def _thrust_arrow(
    thruster: Thruster, thrust_n: float, angle: float | None = None
) -> ArrowPrimitive:
    """An arrow at the thruster along the force it gives the hull (arrow_heading)."""
    length = min(abs(thrust_n) * ARROW_M_PER_N, ARROW_MAX_M)
    heading = arrow_heading(thruster, thrust_n, angle)
    return ArrowPrimitive(
        pose=Pose(
            position=Vector3(x=thruster.x, y=thruster.y, z=0.0),
            orientation=yaw_quaternion(heading),
        ),
        shaft_length=length * 0.75,
        shaft_diameter=0.02,
        head_length=length * 0.25,
        head_diameter=0.05,
        color=THRUST,
    )


def scene(
    stamp_ns: int,
    setpoint: Sequence[float] | None,
    track: Sequence[tuple[float, float]],
    thrust_n: dict[str, float],
    thrusters: Sequence[Thruster],
    angles: dict[str, float] | None = None,
) -> SceneUpdate:
    """The vessel outline with its thrust arrows, the setpoint outline and the track so far."""
    t = timestamp(stamp_ns)
    vessel = SceneEntity(
        timestamp=t,
        frame_id=BODY_FRAME,
        id="vessel",
        frame_locked=True,
        lines=[_outline(_identity(), VESSEL, 3.0)],
        arrows=[
            _thrust_arrow(th, thrust_n[th.name], (angles or {}).get(th.name))
            for th in thrusters
            if th.name in thrust_n
        ],
    )
    entities = [vessel]
    if setpoint is not None:
        where = Pose(
            position=Vector3(x=float(setpoint[0]), y=float(setpoint[1]), z=0.0),
            orientation=yaw_quaternion(float(setpoint[2])),
        )
        target = SceneEntity(
            timestamp=t, frame_id=WORLD_FRAME, id="setpoint", lines=[_outline(where, SETPOINT, 2.0)]
        )
        entities.append(target)
    if len(track) > 1:
        line = LinePrimitive(
            type=LinePrimitiveLineType.LineStrip,
            pose=_identity(),
            thickness=2.0,
            scale_invariant=True,
            points=[Point3(x=x, y=y, z=0.0) for x, y in track],
            color=TRACK,
        )
        entities.append(SceneEntity(timestamp=t, frame_id=WORLD_FRAME, id="track", lines=[line]))
    return SceneUpdate(entities=entities)
