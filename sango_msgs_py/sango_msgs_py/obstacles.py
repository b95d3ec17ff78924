"""``obstacles``: people as a sensor_msgs/PointCloud2, one point per person, frame ``map``.

| field | type | meaning |
|---|---|---|
| x, y, z | float64 | position (m); z = 0 (x, y, z let RViz draw the cloud) |
| vx, vy | float64 | velocity (m/s) |
| radius | float64 | body radius (m) |
| id | int32 | stable person id (the simulator's index) |

float64 keeps positions bit-exact, so the policy node sees what the simulator holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from . import names
from .cloud import cloud_dtype, from_cloud, to_cloud
from .errors import MessageError
from .limits import MAX_CLOUD_PEOPLE, MAX_COORD_M, MAX_PERSON_ID, MAX_RADIUS_M, MAX_SPEED_MPS
from .stamps import check_frame, from_stamp, to_stamp

OBSTACLE_FIELDS = [
    ("x", "f8"),
    ("y", "f8"),
    ("z", "f8"),
    ("vx", "f8"),
    ("vy", "f8"),
    ("radius", "f8"),
    ("id", "i4"),
]
OBSTACLE_DTYPE = cloud_dtype(OBSTACLE_FIELDS)


@dataclass(frozen=True, eq=False)
class Obstacles:
    ids: NDArray[np.int64]
    xy: NDArray[np.float64]
    vel: NDArray[np.float64]
    radius_m: NDArray[np.float64]
    stamp_ns: int


def obstacles_to_msg(
    xy: NDArray[np.float64],
    vel: NDArray[np.float64],
    radius_m: float | NDArray[np.float64],
    stamp_ns: int,
    ids: NDArray[np.integer] | None = None,
) -> PointCloud2:
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(vel, dtype=np.float64).reshape(-1, 2)
    n = len(p)
    if len(v) != n:
        raise MessageError(f"obstacles: {n} positions but {len(v)} velocities")
    rows = np.zeros(n, dtype=OBSTACLE_DTYPE)
    rows["x"], rows["y"] = p[:, 0], p[:, 1]
    rows["vx"], rows["vy"] = v[:, 0], v[:, 1]
    rows["radius"] = np.broadcast_to(np.asarray(radius_m, dtype=np.float64), (n,))
    rows["id"] = np.arange(n) if ids is None else np.asarray(ids)
    return to_cloud(rows, Header(stamp=to_stamp(stamp_ns), frame_id=names.MAP_FRAME))


def obstacles_from_msg(msg: PointCloud2) -> Obstacles:
    """Decode and check: frame ``map``, the fields above, finite values, unique ids.

    An empty cloud (no people) is valid; a cloud without the fields is not.
    """
    check_frame("obstacles", msg.header.frame_id, names.MAP_FRAME)
    rows = from_cloud(msg, dict(OBSTACLE_FIELDS), "obstacles")
    xy = np.stack([rows["x"], rows["y"]], axis=1)
    vel = np.stack([rows["vx"], rows["vy"]], axis=1)
    rad = rows["radius"].astype(np.float64)
    if len(rows) > MAX_CLOUD_PEOPLE:
        raise MessageError(f"obstacles: {len(rows)} people, more than {MAX_CLOUD_PEOPLE:,}")
    if not (np.isfinite(xy).all() and np.isfinite(vel).all() and np.isfinite(rad).all()):
        raise MessageError("obstacles: non-finite position, velocity or radius")
    if not (np.abs(xy) <= MAX_COORD_M).all():
        raise MessageError(f"obstacles: a position is over {MAX_COORD_M:g} m from the origin")
    if not (np.abs(vel) <= MAX_SPEED_MPS).all():
        raise MessageError(f"obstacles: a velocity is over {MAX_SPEED_MPS:g} m/s")
    if (rad < 0).any() or (rad > MAX_RADIUS_M).any():
        raise MessageError(f"obstacles: a radius is negative or over {MAX_RADIUS_M:g} m")
    ids = rows["id"].astype(np.int64)
    if len(ids) and (ids.min() < 0 or ids.max() > MAX_PERSON_ID):
        raise MessageError(f"obstacles: ids must be in 0..{MAX_PERSON_ID}")
    if len(np.unique(ids)) != len(ids):
        raise MessageError("obstacles: duplicate ids")
    return Obstacles(ids=ids, xy=xy, vel=vel, radius_m=rad, stamp_ns=from_stamp(msg.header.stamp))
