"""A coarse planning grid for people (and the A* baseline) over a fine occupancy grid."""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..worlds.grid import GridMap
from .astar import astar
from .flow import FlowField

FIELD_CACHE_BYTES = 16 * 2**20
"""Memory bound of the unit-cost fields a PlanGrid keeps (:meth:`PlanGrid.flow_next`)."""


class PlanGrid:
    """Cells of ``cell_m`` whose centre keeps ``clearance_m`` from every obstacle.

    Planning on this grid is what makes noisy A* cheap on 0.1 m MOSANG maps; its free cells are
    labelled by connected region so destinations are always reachable.
    """

    def __init__(self, grid: GridMap, cell_m: float, clearance_m: float) -> None:
        self.grid = grid
        self.cell_m = max(cell_m, grid.resolution_m)
        self.cols = max(1, math.floor(grid.width_m / self.cell_m))
        self.rows = max(1, math.floor(grid.height_m / self.cell_m))
        rr, cc = np.mgrid[0 : self.rows, 0 : self.cols]
        centers = np.stack([(cc.ravel() + 0.5) * self.cell_m, (rr.ravel() + 0.5) * self.cell_m], 1)
        dist, _ = grid.obstacle_distance(centers)
        self.free: NDArray[np.bool_] = (dist >= clearance_m).reshape(self.rows, self.cols)
        self.labels, n = ndimage.label(self.free, structure=np.ones((3, 3), dtype=bool))
        sizes = np.bincount(self.labels.ravel(), minlength=n + 1)
        sizes[0] = 0
        self.main_label = int(np.argmax(sizes)) if n else 0
        self._main_cells = (
            np.argwhere(self.labels == self.main_label) if n else np.zeros((0, 2), dtype=np.int64)
        )
        # Flat index of the nearest free cell of every cell (a person pushed into a blocked one).
        if self.free.any():
            _, idx = ndimage.distance_transform_edt(~self.free, return_indices=True)
            self.nearest_free_flat: NDArray[np.int64] = idx[0] * self.cols + idx[1]
        else:
            self.nearest_free_flat = np.zeros(self.free.shape, dtype=np.int64)
        self._fields: OrderedDict[tuple[int, int], NDArray[np.int32]] = OrderedDict()
        self._field_cap = max(1, FIELD_CACHE_BYTES // (4 * self.rows * self.cols))

    def cell_of(self, xy: NDArray[np.float64]) -> tuple[int, int]:
        c = min(max(int(xy[0] / self.cell_m), 0), self.cols - 1)
        r = min(max(int(xy[1] / self.cell_m), 0), self.rows - 1)
        return r, c

    def center(self, rc: tuple[int, int]) -> NDArray[np.float64]:
        return np.array([(rc[1] + 0.5) * self.cell_m, (rc[0] + 0.5) * self.cell_m])

    def nearest_free(self, xy: NDArray[np.float64]) -> tuple[int, int] | None:
        """The free cell of the main region nearest to a point."""
        if len(self._main_cells) == 0:
            return None
        r, c = self.cell_of(xy)
        if self.labels[r, c] == self.main_label:
            return r, c
        d = np.abs(self._main_cells - np.array([r, c])).sum(axis=1)
        k = int(np.argmin(d))
        return int(self._main_cells[k, 0]), int(self._main_cells[k, 1])

    def random_free(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """A random point (cell centre) in the main free region."""
        k = int(rng.integers(len(self._main_cells)))
        return self.center((int(self._main_cells[k, 0]), int(self._main_cells[k, 1])))

    @property
    def n_main(self) -> int:
        return len(self._main_cells)

    @property
    def main_cells(self) -> NDArray[np.int64]:
        """(n_main, 2): row and column of every cell of the main region, in row-major order
        (``random_free`` draws an index into these)."""
        return self._main_cells

    def flow_next(self, dest: tuple[int, int]) -> NDArray[np.int32]:
        """Every cell's optimal next cell towards ``dest`` with unit costs: the
        ``next_flat`` of ``FlowField(self.free, dest, None)``, read-only.

        That field depends on nothing but ``free`` and ``dest``, and a MOSANG world keeps one
        PlanGrid for all its episodes (each draws 8 destinations from the main region), so
        fields are kept for the next episodes, least recently used out first, within
        FIELD_CACHE_BYTES. One field is 4 bytes per cell (int32: flat indices are small):
        3 KB on env-1's 24 x 32 grid, 9.4 KB on env-3's 42 x 56, so every destination of
        those worlds stays."""
        key = (int(dest[0]), int(dest[1]))
        nxt = self._fields.get(key)
        if nxt is None:
            nxt = FlowField(self.free, key, None).next_flat.astype(np.int32)
            nxt.flags.writeable = False
            self._fields[key] = nxt
            if len(self._fields) > self._field_cap:
                self._fields.popitem(last=False)
        else:
            self._fields.move_to_end(key)
        return nxt

    def plan(
        self,
        start_xy: NDArray[np.float64],
        goal_xy: NDArray[np.float64],
        cost: NDArray[np.float64] | None = None,
        blocked: NDArray[np.bool_] | None = None,
    ) -> list[NDArray[np.float64]] | None:
        """Waypoints (world metres, cell centres) from start to goal, ending at ``goal_xy``."""
        s = self.nearest_free(start_xy)
        g = self.nearest_free(goal_xy)
        if s is None or g is None:
            return None
        free = self.free if blocked is None else (self.free & ~blocked)
        if blocked is not None:
            free[s] = True
            free[g] = True
        cells = astar(free, s, g, cost)
        if cells is None:
            return None
        pts = [self.center(rc) for rc in cells[1:]]
        pts.append(np.asarray(goal_xy, dtype=float))
        return pts
