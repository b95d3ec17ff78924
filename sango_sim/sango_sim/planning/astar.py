"""A* on an 8-connected grid with optional per-cell costs (the basis of noisy A*)."""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import NDArray

_SQRT2 = math.sqrt(2.0)
_MOVES = (
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (1, 1, _SQRT2),
    (1, -1, _SQRT2),
    (-1, 1, _SQRT2),
    (-1, -1, _SQRT2),
)


def astar(
    free: NDArray[np.bool_],
    start: tuple[int, int],
    goal: tuple[int, int],
    cost: NDArray[np.float64] | None = None,
) -> list[tuple[int, int]] | None:
    """Shortest 8-connected path of (row, col) cells from ``start`` to ``goal``, or None.

    A step costs its length (1 or sqrt 2) times the mean ``cost`` of its two cells (all >= 1,
    so the octile heuristic stays admissible and the path is optimal for those costs).
    Diagonal steps may not cut the corner of a blocked cell.
    """
    rows, cols = free.shape
    sr, sc = start
    gr, gc = goal
    if not (0 <= sr < rows and 0 <= sc < cols and 0 <= gr < rows and 0 <= gc < cols):
        return None
    if not free[sr, sc] or not free[gr, gc]:
        return None
    if cost is not None and float(np.min(cost)) < 1.0:
        raise ValueError("cost must be >= 1 everywhere (admissible heuristic)")
    fr = free.tolist()
    cs = cost.tolist() if cost is not None else None
    g: dict[tuple[int, int], float] = {(sr, sc): 0.0}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    closed: set[tuple[int, int]] = set()

    def h(r: int, c: int) -> float:
        dr, dc = abs(r - gr), abs(c - gc)
        return (dr + dc) + (_SQRT2 - 2.0) * min(dr, dc)

    heap: list[tuple[float, float, int, int]] = [(h(sr, sc), 0.0, sr, sc)]
    while heap:
        _, gcur, r, c = heapq.heappop(heap)
        if (r, c) in closed:
            continue
        if r == gr and c == gc:
            path = [(r, c)]
            while path[-1] in parent:
                path.append(parent[path[-1]])
            return path[::-1]
        closed.add((r, c))
        for dr, dc, step in _MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or not fr[nr][nc]:
                continue
            if dr and dc and not (fr[r + dr][c] and fr[r][c + dc]):
                continue
            w = step if cs is None else step * 0.5 * (cs[r][c] + cs[nr][nc])
            ng = gcur + w
            if ng < g.get((nr, nc), math.inf):
                g[(nr, nc)] = ng
                parent[(nr, nc)] = (r, c)
                heapq.heappush(heap, (ng + h(nr, nc), ng, nr, nc))
    return None


def path_length(path: list[tuple[int, int]]) -> float:
    """Length of a cell path in cells."""
    return float(sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:])))
