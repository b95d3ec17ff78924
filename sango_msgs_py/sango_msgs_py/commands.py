"""``cmd_move`` (std_msgs/UInt8 king move 0-8), ``cmd_move/stamp`` and ``cmd_vel``.

King moves in the paper's order: 0 up, 1 down, 2 left, 3 right, 4 right-up, 5 left-up,
6 right-down, 7 left-down, 8 stay.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Twist, Vector3
from std_msgs.msg import Header, UInt8

from sango_sim.actions import KING_MOVES, N_ACTIONS, STAY

from . import names
from .errors import MessageError
from .stamps import from_stamp, to_stamp

N_MOVES = N_ACTIONS
__all__ = [
    "STAY",
    "move_from_msg",
    "move_stamp_from_msg",
    "move_stamp_to_msg",
    "move_to_msg",
    "move_to_twist",
]


def move_to_msg(move: int) -> UInt8:
    m = int(move)
    if not 0 <= m < N_MOVES:
        raise MessageError(f"cmd_move: move must be 0..8, got {move}")
    return UInt8(data=m)


def move_from_msg(msg: UInt8) -> int:
    """The king move, or MessageError for values outside 0..8."""
    m = int(msg.data)
    if not 0 <= m < N_MOVES:
        raise MessageError(f"cmd_move: move must be 0..8, got {m}")
    return m


def move_stamp_to_msg(stamp_ns: int) -> Header:
    """The echo of the step a command answers (its odom/scan stamp), frame ``map``."""
    return Header(stamp=to_stamp(stamp_ns), frame_id=names.MAP_FRAME)


def move_stamp_from_msg(msg: Header) -> int:
    return from_stamp(msg.stamp)


def move_to_twist(move: int, speed_mps: float) -> Twist:
    """A velocity along the move's direction at ``speed_mps`` (zero for stay), map axes."""
    dx, dy = (int(v) for v in KING_MOVES[int(move)])
    norm = math.hypot(dx, dy)
    k = speed_mps / norm if norm else 0.0
    return Twist(linear=Vector3(x=dx * k, y=dy * k, z=0.0))
