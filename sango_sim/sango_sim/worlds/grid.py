"""The occupancy grid every other part of the simulator reads.

Cell (row, col) covers x in [col*res, (col+1)*res) and y in [row*res, (row+1)*res): row 0 is
the bottom (y = 0), so the array's layout matches ROS's OccupancyGrid with origin (0, 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from .. import kernels

FREE, WALL, STATIC, BOUNDARY = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class GridMap:
    """Cells FREE / WALL / STATIC / BOUNDARY at ``resolution_m`` metres per cell."""

    cells: NDArray[np.int8]
    resolution_m: float
    occupied: NDArray[np.bool_] = field(init=False, repr=False)
    nearest_squares: NDArray[np.float64] = field(init=False, repr=False)
    """(rows * cols, 9, 2): lower-left corners of the obstacle squares nearest each cell and
    its 8 neighbours (inf with no obstacle); what the compiled distance kernels read."""

    def __post_init__(self) -> None:
        cells = np.ascontiguousarray(self.cells, dtype=np.int8)
        object.__setattr__(self, "cells", cells)
        occ = cells != FREE
        object.__setattr__(self, "occupied", occ)
        # For every cell: lower-left corners of the nearest obstacle squares of it and of its 8
        # neighbours, so a point's distance to obstacles is 9 point-square distances. With no
        # obstacle anywhere the corners are at infinity, so every distance is inf.
        rows, cols = occ.shape
        if occ.any():
            _, idx = ndimage.distance_transform_edt(~occ, return_indices=True)
            cand = kernels.nearest_squares(
                np.ascontiguousarray(idx[0]),
                np.ascontiguousarray(idx[1]),
                float(self.resolution_m),
            )
        else:
            cand = np.full((rows * cols, 9, 2), np.inf)
        object.__setattr__(self, "nearest_squares", cand)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.cells.shape[0]), int(self.cells.shape[1]))

    @property
    def width_m(self) -> float:
        return self.cells.shape[1] * self.resolution_m

    @property
    def height_m(self) -> float:
        return self.cells.shape[0] * self.resolution_m

    def cell_of(self, xy: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """(rows, cols) of points, clipped into the grid."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        cols = np.minimum(
            np.maximum((p[:, 0] / self.resolution_m).astype(np.int64), 0), self.cells.shape[1] - 1
        )
        rows = np.minimum(
            np.maximum((p[:, 1] / self.resolution_m).astype(np.int64), 0), self.cells.shape[0] - 1
        )
        return rows, cols

    def center_of(self, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> NDArray[np.float64]:
        """World coordinates of cell centres."""
        r = np.asarray(rows, dtype=float)
        c = np.asarray(cols, dtype=float)
        return np.stack([(c + 0.5) * self.resolution_m, (r + 0.5) * self.resolution_m], axis=-1)

    def kind_at(self, xy: NDArray[np.float64]) -> NDArray[np.int8]:
        """Cell kind under each point; points outside the grid count as BOUNDARY."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        inside = (
            (p[:, 0] >= 0) & (p[:, 1] >= 0) & (p[:, 0] < self.width_m) & (p[:, 1] < self.height_m)
        )
        rows, cols = self.cell_of(p)
        out = self.cells[rows, cols].copy()
        out[~inside] = BOUNDARY
        return out

    def first_blocked(self, x: float, y: float, dx: int, dy: int, n: int) -> int:
        """`kind_at_point` of (x + k dx res, y + k dy res) for k = 1..n: the first kind that is
        not FREE, or FREE (one compiled call for the robot's move of n cells)."""
        return int(
            kernels.first_blocked(self.cells, float(self.resolution_m), x, y, dx, dy, n, BOUNDARY)
        )

    def kind_at_point(self, x: float, y: float) -> int:
        """`kind_at` of one point, in scalar arithmetic (the robot's move check)."""
        rows, cols = self.cells.shape
        res = self.resolution_m
        if not (x >= 0 and y >= 0 and x < cols * res and y < rows * res):
            return BOUNDARY
        return int(self.cells[min(int(y / res), rows - 1), min(int(x / res), cols - 1)])

    def obstacle_distance(
        self, xy: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Distance from each point to the nearest occupied cell (as a square), and the unit
        vector pointing from that obstacle to the point (zero when the point is inside one).

        Exact to the square of the nearest obstacle of the point's cell and its 8 neighbours.
        """
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        rows, cols = self.cells.shape
        return kernels.obstacle_distance(
            np.ascontiguousarray(p[:, 0]),
            np.ascontiguousarray(p[:, 1]),
            self.nearest_squares,
            float(self.resolution_m),
            rows,
            cols,
        )

    def boundary_distance(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance to the environment boundary (the inner edge of the outer wall ring)."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        r = self.resolution_m
        return np.minimum.reduce(
            [p[:, 0] - r, self.width_m - r - p[:, 0], p[:, 1] - r, self.height_m - r - p[:, 1]]
        )

    def boundary_distance_at(self, x: float, y: float) -> float:
        """`boundary_distance` of one point, in scalar arithmetic."""
        r = self.resolution_m
        return min(x - r, self.width_m - r - x, y - r, self.height_m - r - y)

    def free_cells(self) -> NDArray[np.int64]:
        """(k, 2) array of (row, col) of free cells."""
        return np.argwhere(~self.occupied)
