"""Distance fields to a destination on the planning grid (one backward Dijkstra each).

Every person heading to the same destination follows the same optimal paths, so one Dijkstra
per destination (compiled, see kernels.py) replaces one Python A* per person and per course. The
path a person follows from any cell is exactly the optimal path for the field's cell costs,
which is what A* with the same costs returns (tests compare both).
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from .. import kernels

_OFFS = np.array([(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)])
_STEP = np.array([1, 1, 1, 1, math.sqrt(2), math.sqrt(2), math.sqrt(2), math.sqrt(2)])


_UNIT_COSTS: dict[tuple[int, int], NDArray[np.float64]] = {}


def _unit_costs(shape: tuple[int, int]) -> NDArray[np.float64]:
    """An array of ones of ``shape``, kept per shape: unit-cost fields (the robot's goal
    field every episode) need not fill a fresh one each time. Only kernels.flow_field reads
    it (it stays writeable so the kernel sees one argument type for every cost array)."""
    ones = _UNIT_COSTS.get(shape)
    if ones is None:
        if len(_UNIT_COSTS) >= 8:
            _UNIT_COSTS.clear()
        ones = _UNIT_COSTS[shape] = np.ones(shape)
    return ones


class FlowField:
    """Optimal next cell towards one destination from every free cell.

    Moves are the 8 neighbours without corner cutting; an edge costs its length (cells) times
    the mean of its two cells' costs (1 everywhere when ``cost`` is None). Ties between
    equally good next cells go to the first neighbour in ``_OFFS`` order.
    """

    def __init__(
        self, free: NDArray[np.bool_], dest: tuple[int, int], cost: NDArray[np.float64] | None
    ) -> None:
        rows, cols = free.shape
        free = np.ascontiguousarray(free, dtype=bool)
        if cost is None:
            c = _unit_costs(free.shape)  # valid by construction
        else:
            c = np.ascontiguousarray(cost, dtype=float)
            if c.shape != free.shape or not (np.isfinite(c[free]).all() and (c[free] > 0).all()):
                raise ValueError("FlowField: cost must have the grid's shape, finite and > 0")
        self.dest = dest
        self.shape = (rows, cols)
        dist, nxt = kernels.flow_field(free, c, dest[0] * cols + dest[1], _OFFS, _STEP)
        self.dist: NDArray[np.float64] = dist.reshape(rows, cols)
        self.next_flat: NDArray[np.int64] = nxt

    @cached_property
    def reachable(self) -> NDArray[np.bool_]:
        """Cells from which the destination can be reached (finite distance)."""
        return np.isfinite(self.dist)

    def path(self, start: tuple[int, int], max_len: int = 100_000) -> list[tuple[int, int]]:
        """The recorded optimal path of cells from ``start`` to the destination."""
        return follow_path(self.next_flat, self.shape[1], start, self.dest, max_len)


def follow_path(
    next_flat: NDArray[np.integer],
    cols: int,
    start: tuple[int, int],
    dest: tuple[int, int],
    max_len: int = 100_000,
) -> list[tuple[int, int]]:
    """The cells from ``start`` along a field's next cells (``FlowField.next_flat``) to its
    destination ``dest``; [] when ``start`` cannot reach it. A field's unreachable cells, and
    no other cell but the destination, point to themselves (see kernels.flow_field), so the
    next cells alone tell reachability."""
    flat = start[0] * cols + start[1]
    goal = dest[0] * cols + dest[1]
    if flat != goal and int(next_flat[flat]) == flat:
        return []
    out = [start]
    while flat != goal and len(out) < max_len:
        flat = int(next_flat[flat])
        out.append((flat // cols, flat % cols))
    return out
