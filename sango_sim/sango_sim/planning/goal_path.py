"""The static shortest way to the goal: geodesic distance and a look-ahead waypoint.

Paths keep ``clearance_m`` from walls and obstacles (a path that hugs walls makes a robot on
a 0.5 m king-move lattice clip corners). Points off that corridor are mapped to the nearest
cell on it. The simulator (reward progress, observation waypoint) and the ROS policy node
(from the map topic) both use this class, so both see the same waypoint.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..worlds.grid import GridMap
from .flow import FlowField


def path_mask(grid: GridMap, clearance_m: float) -> NDArray[np.bool_]:
    """Free cells whose centre keeps ``clearance_m`` from every obstacle."""
    free = ~grid.occupied
    rows, cols = np.nonzero(free)
    mask = np.zeros_like(free)
    if len(rows):
        clear, _ = grid.obstacle_distance(grid.center_of(rows, cols))
        mask[rows, cols] = clear >= clearance_m
    return mask


def nearest_mask_cells(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """(2, rows, cols): row and column of the nearest ``mask`` cell of every cell."""
    _, idx = ndimage.distance_transform_edt(~mask, return_indices=True)
    return np.asarray(idx, dtype=np.int64)


class GoalPath:
    """Distance field to the goal over the clearance mask of a grid."""

    def __init__(
        self,
        grid: GridMap,
        goal_xy: NDArray[np.float64],
        clearance_m: float,
        mask: NDArray[np.bool_] | None = None,
        mask_nearest: NDArray[np.int64] | None = None,
    ) -> None:
        """``mask``: :func:`path_mask` of the grid, if already built; ``mask_nearest``: the
        (2, rows, cols) indices of every cell's nearest mask cell, if already built."""
        self.grid = grid
        self.goal_xy = np.asarray(goal_xy, dtype=float)
        self.mask = path_mask(grid, clearance_m) if mask is None else mask
        gr, gc = grid.cell_of(self.goal_xy)
        goal_cell = (int(gr[0]), int(gc[0]))
        m = self.mask
        if not m[goal_cell]:
            m = m.copy()
            m[goal_cell] = True
            mask_nearest = None
        self.field = FlowField(m, goal_cell, None)
        # nearest corridor cell of every cell, for points off the corridor
        idx = nearest_mask_cells(m) if mask_nearest is None else mask_nearest
        self._near = idx  # the static world's own array when it was given (not a view of it)
        self._rows, self._cols = grid.cells.shape
        self._res = grid.resolution_m

    def _cell(self, xy: NDArray[np.float64]) -> tuple[int, int]:
        return self._cell_at(float(xy[0]), float(xy[1]))

    def _cell_at(self, x: float, y: float) -> tuple[int, int]:
        # Scalar arithmetic: this runs several times per step on one point.
        c = min(max(int(x / self._res), 0), self._cols - 1)
        r = min(max(int(y / self._res), 0), self._rows - 1)
        near = self._near
        return int(near[0, r, c]), int(near[1, r, c])

    def geodesic_m(self, xy: NDArray[np.float64]) -> float:
        """Path distance (m) to the goal; inf where the goal cannot be reached."""
        return self.geodesic_at(float(xy[0]), float(xy[1]))

    def geodesic_at(self, x: float, y: float) -> float:
        """`geodesic_m` of the point (x, y)."""
        r, c = self._cell_at(x, y)
        return float(self.field.dist[r, c]) * self.grid.resolution_m

    def geodesics_m(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """`geodesic_m` of every finite (n, 2) point: the same cells (``int()`` truncates as
        ``astype`` does) and the same products."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        c = np.clip((pts[:, 0] / self._res).astype(np.int64), 0, self._cols - 1)
        r = np.clip((pts[:, 1] / self._res).astype(np.int64), 0, self._rows - 1)
        near = self._near
        return self.field.dist[near[0, r, c], near[1, r, c]] * self.grid.resolution_m

    def waypoint(self, xy: NDArray[np.float64], lookahead_m: float = 1.0) -> NDArray[np.float64]:
        """The point ``lookahead_m`` along the path from ``xy`` (the goal when that is nearer)."""
        res = self.grid.resolution_m
        hops = max(1, round(lookahead_m / res))
        r, c = self._cell(xy)
        cols = self.field.shape[1]
        nxt = self.field.next_flat
        flat = r * cols + c
        for _ in range(hops):
            flat = int(nxt[flat])
        p = np.array([(flat % cols + 0.5) * res, (flat // cols + 0.5) * res])
        if math.dist(p, self.goal_xy) < res:
            return self.goal_xy.copy()
        return p
