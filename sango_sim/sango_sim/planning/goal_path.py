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


class GoalPath:
    """Distance field to the goal over the clearance mask of a grid."""

    def __init__(
        self,
        grid: GridMap,
        goal_xy: NDArray[np.float64],
        clearance_m: float,
        mask: NDArray[np.bool_] | None = None,
    ) -> None:
        self.grid = grid
        self.goal_xy = np.asarray(goal_xy, dtype=float)
        self.mask = path_mask(grid, clearance_m) if mask is None else mask
        gr, gc = grid.cell_of(self.goal_xy)
        goal_cell = (int(gr[0]), int(gc[0]))
        m = self.mask.copy()
        m[goal_cell] = True
        self.field = FlowField(m, goal_cell, None)
        # nearest corridor cell of every cell, for points off the corridor
        _, idx = ndimage.distance_transform_edt(~m, return_indices=True)
        self._near_r, self._near_c = idx[0], idx[1]

    def _cell(self, xy: NDArray[np.float64]) -> tuple[int, int]:
        r, c = self.grid.cell_of(xy)
        return int(self._near_r[r[0], c[0]]), int(self._near_c[r[0], c[0]])

    def geodesic_m(self, xy: NDArray[np.float64]) -> float:
        """Path distance (m) to the goal; inf where the goal cannot be reached."""
        r, c = self._cell(xy)
        return float(self.field.dist[r, c]) * self.grid.resolution_m

    def waypoint(self, xy: NDArray[np.float64], lookahead_m: float = 1.0) -> NDArray[np.float64]:
        """The point ``lookahead_m`` along the path from ``xy`` (the goal when that is nearer)."""
        hops = max(1, round(lookahead_m / self.grid.resolution_m))
        r, c = self._cell(xy)
        nr, nc = self.field.next_cells(np.array([r]), np.array([c]), hops)
        p = self.grid.center_of(nr, nc)[0]
        if math.dist(p, self.goal_xy) < self.grid.resolution_m:
            return self.goal_xy.copy()
        return p
