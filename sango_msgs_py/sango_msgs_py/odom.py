"""nav_msgs/Odometry and geometry_msgs/PoseStamped <-> the agent's and goal's positions.

The robot does king's moves on the map's axes and has no heading: poses carry the identity
orientation, so ``base_link`` is ``map`` shifted to the robot (scan angle 0 is map +x).
Odometry's twist is the last move's displacement / dt, in ``base_link`` (= map axes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import (
    Point,
    Pose,
    PoseStamped,
    Quaternion,
    Transform,
    TransformStamped,
    Twist,
    Vector3,
)
from nav_msgs.msg import Odometry
from numpy.typing import NDArray
from std_msgs.msg import Header

from . import names
from .errors import MessageError
from .limits import MAX_SPEED_MPS, check_xy
from .stamps import check_frame, from_stamp, to_stamp


@dataclass(frozen=True, eq=False)
class OdomData:
    xy: NDArray[np.float64]
    vel_xy: NDArray[np.float64]
    stamp_ns: int


@dataclass(frozen=True, eq=False)
class GoalData:
    xy: NDArray[np.float64]
    stamp_ns: int


def _xy(what: str, x: float, y: float) -> NDArray[np.float64]:
    check_xy(what, x, y)
    return np.array([x, y], dtype=np.float64)


def _pose(xy: NDArray[np.float64]) -> Pose:
    return Pose(
        position=Point(x=float(xy[0]), y=float(xy[1]), z=0.0),
        orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
    )


def odom_to_msg(xy: NDArray[np.float64], vel_xy: NDArray[np.float64], stamp_ns: int) -> Odometry:
    msg = Odometry(
        header=Header(stamp=to_stamp(stamp_ns), frame_id=names.MAP_FRAME),
        child_frame_id=names.BASE_FRAME,
    )
    msg.pose.pose = _pose(xy)
    msg.twist.twist = Twist(linear=Vector3(x=float(vel_xy[0]), y=float(vel_xy[1]), z=0.0))
    return msg


def odom_from_msg(msg: Odometry) -> OdomData:
    """Decode and check: frame ``map``, child ``base_link``, finite position and velocity."""
    check_frame("odom", msg.header.frame_id, names.MAP_FRAME)
    if msg.child_frame_id != names.BASE_FRAME:
        raise MessageError(
            f"odom: child_frame_id must be {names.BASE_FRAME!r}, got {msg.child_frame_id!r}"
        )
    p = msg.pose.pose.position
    v = msg.twist.twist.linear
    vel = np.array([v.x, v.y], dtype=np.float64)
    if not (np.abs(vel) <= MAX_SPEED_MPS).all():  # False for NaN too
        raise MessageError(
            f"odom: velocity ({v.x}, {v.y}) must be finite and within {MAX_SPEED_MPS:g} m/s"
        )
    return OdomData(_xy("odom", p.x, p.y), vel, from_stamp(msg.header.stamp))


def goal_to_msg(xy: NDArray[np.float64], stamp_ns: int) -> PoseStamped:
    return PoseStamped(
        header=Header(stamp=to_stamp(stamp_ns), frame_id=names.MAP_FRAME), pose=_pose(xy)
    )


def goal_from_msg(msg: PoseStamped) -> GoalData:
    check_frame("goal_pose", msg.header.frame_id, names.MAP_FRAME)
    p = msg.pose.position
    return GoalData(_xy("goal_pose", p.x, p.y), from_stamp(msg.header.stamp))


def odom_transform(odom: Odometry) -> TransformStamped:
    """The ``map`` -> ``base_link`` transform of an odometry message (for ``/tf``)."""
    p = odom.pose.pose.position
    return TransformStamped(
        header=odom.header,
        child_frame_id=odom.child_frame_id,
        transform=Transform(
            translation=Vector3(x=p.x, y=p.y, z=p.z), rotation=odom.pose.pose.orientation
        ),
    )
