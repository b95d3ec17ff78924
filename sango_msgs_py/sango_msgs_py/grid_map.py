"""nav_msgs/OccupancyGrid <-> the simulator's cell grid.

Both are row-major from the bottom row: cell (row, col) covers x in [col*res, (col+1)*res)
and y in [row*res, (row+1)*res), so the grid's origin is (0, 0) with identity orientation.
FREE (0) travels as 0 and every occupied kind (wall, static obstacle, boundary) as 100;
decoding gives FREE or OCCUPIED (unknown, -1, counts as occupied). ``resolution`` is a
float32 in the message; decoding recovers the decimal (0.1 comes back as 0.1, not
0.10000000149).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from nav_msgs.msg import MapMetaData, OccupancyGrid
from numpy.typing import NDArray
from std_msgs.msg import Header

from . import names
from .errors import MessageError
from .limits import MAX_MAP_CELLS
from .scan import f32_decimal
from .stamps import check_frame, from_stamp, to_stamp

FREE_CELL = 0
"""sango_sim.worlds.grid.FREE."""
OCCUPIED_CELL = 1
"""What every occupied message cell decodes to (sango_sim.worlds.grid.WALL)."""
OCCUPIED_VALUE = 100


@dataclass(frozen=True, eq=False)
class MapData:
    cells: NDArray[np.int8]
    """(rows, cols) FREE_CELL / OCCUPIED_CELL, row 0 at y = 0."""
    resolution_m: float
    stamp_ns: int

    @property
    def occupied(self) -> NDArray[np.bool_]:
        return self.cells != FREE_CELL


def map_to_msg(cells: NDArray[np.integer], resolution_m: float, stamp_ns: int) -> OccupancyGrid:
    """The occupancy grid of simulator cells (any non-FREE cell is 100)."""
    c = np.asarray(cells)
    if c.ndim != 2 or c.size == 0:
        raise MessageError(f"map: cells must be a non-empty 2-D array, got shape {c.shape}")
    data = np.where(c == FREE_CELL, 0, OCCUPIED_VALUE).astype(np.int8).ravel()
    stamp = to_stamp(stamp_ns)
    info = MapMetaData(
        map_load_time=stamp,
        resolution=float(resolution_m),
        width=int(c.shape[1]),
        height=int(c.shape[0]),
    )
    info.origin.orientation.w = 1.0
    return OccupancyGrid(
        header=Header(stamp=stamp, frame_id=names.MAP_FRAME), info=info, data=data
    )


def map_from_msg(msg: OccupancyGrid) -> MapData:
    """Decode and check: frame ``map``, origin (0, 0) unrotated, sizes matching the data."""
    check_frame("map", msg.header.frame_id, names.MAP_FRAME)
    info = msg.info
    w, h = int(info.width), int(info.height)
    if w == 0 or h == 0:
        raise MessageError("map: width and height must be > 0")
    if w * h > MAX_MAP_CELLS:
        raise MessageError(f"map: {w} x {h} cells, more than {MAX_MAP_CELLS:,}")
    if len(msg.data) != w * h:
        raise MessageError(f"map: {len(msg.data)} cells, width*height is {w * h}")
    res = f32_decimal(info.resolution)
    if not (np.isfinite(res) and res > 0):
        raise MessageError(f"map: resolution must be > 0, got {info.resolution}")
    o = info.origin
    if (o.position.x, o.position.y) != (0.0, 0.0) or (
        o.orientation.x,
        o.orientation.y,
        o.orientation.z,
        abs(o.orientation.w),
    ) != (0.0, 0.0, 0.0, 1.0):
        raise MessageError("map: origin must be (0, 0) with identity orientation")
    raw = np.frombuffer(memoryview(msg.data).cast("b"), dtype=np.int8).reshape(h, w)
    cells = np.where(raw == 0, FREE_CELL, OCCUPIED_CELL).astype(np.int8)
    return MapData(cells=cells, resolution_m=res, stamp_ns=from_stamp(msg.header.stamp))
