"""Distance fields to a destination on the planning grid (one backward Dijkstra each).

Every person heading to the same destination follows the same optimal paths, so one Dijkstra
per destination (in C, through scipy) replaces one Python A* per person and per course. The
path a person follows from any cell is exactly the optimal path for the field's cell costs,
which is what A* with the same costs returns (tests compare both).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

_OFFS = np.array([(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)])
_STEP = np.array([1, 1, 1, 1, math.sqrt(2), math.sqrt(2), math.sqrt(2), math.sqrt(2)])


def _edges(
    free: NDArray[np.bool_], cost: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    rows, cols = free.shape
    r, c = np.nonzero(free)
    src_all, dst_all, w_all, k_all = [], [], [], []
    for k, ((dr, dc), step) in enumerate(zip(_OFFS, _STEP)):
        nr, nc = r + dr, c + dc
        ok = (nr >= 0) & (nr < rows) & (nc >= 0) & (nc < cols)
        ok[ok] = free[nr[ok], nc[ok]]
        if dr and dc:  # no corner cutting
            a = np.zeros_like(ok)
            b = np.zeros_like(ok)
            a[ok] = free[r[ok] + dr, c[ok]]
            b[ok] = free[r[ok], c[ok] + dc]
            ok &= a & b
        s = r[ok] * cols + c[ok]
        d = nr[ok] * cols + nc[ok]
        src_all.append(s)
        dst_all.append(d)
        w_all.append(step * 0.5 * (cost[r[ok], c[ok]] + cost[nr[ok], nc[ok]]))
        k_all.append(np.full(len(s), k))
    return (
        np.concatenate(src_all),
        np.concatenate(dst_all),
        np.concatenate(w_all),
        np.concatenate(k_all),
    )


class GridEdges:
    """The 8-connected, no-corner-cutting edges of a free grid; reused by every field on it."""

    def __init__(self, free: NDArray[np.bool_]) -> None:
        self.shape = free.shape
        src, dst, _, k = _edges(free, np.ones(free.shape))
        self.src, self.dst = src, dst
        self.step = _STEP[k]

    def weights(self, cost: NDArray[np.float64] | None) -> NDArray[np.float64]:
        if cost is None:
            return self.step
        c = cost.ravel()
        return self.step * 0.5 * (c[self.src] + c[self.dst])


class FlowField:
    """Optimal next cell towards one destination from every free cell."""

    def __init__(
        self,
        free: NDArray[np.bool_],
        dest: tuple[int, int],
        cost: NDArray[np.float64] | None,
        edges: GridEdges | None = None,
    ) -> None:
        rows, cols = free.shape
        e = edges if edges is not None else GridEdges(free)
        src, dst = e.src, e.dst
        w = e.weights(cost)
        n = rows * cols
        graph: csr_matrix = coo_matrix((w, (src, dst)), shape=(n, n)).tocsr()
        self.dest = dest
        self.shape = (rows, cols)
        dist = dijkstra(graph, directed=True, indices=dest[0] * cols + dest[1])
        self.dist: NDArray[np.float64] = np.asarray(dist).reshape(rows, cols)
        # next cell = argmin over neighbours of dist[n] + w(c, n) (edges are symmetric)
        best = np.full(n, np.inf)
        nxt = np.arange(n)
        cand = self.dist.ravel()[dst] + w
        order = np.lexsort((cand, src))
        first = np.ones(len(order), dtype=bool)
        first[1:] = src[order][1:] != src[order][:-1]
        sel = order[first]
        best[src[sel]] = cand[sel]
        nxt[src[sel]] = dst[sel]
        nxt[dest[0] * cols + dest[1]] = dest[0] * cols + dest[1]
        self.next_flat: NDArray[np.int64] = nxt
        self.reachable: NDArray[np.bool_] = np.isfinite(self.dist)

    def next_cells(
        self, rows: NDArray[np.int64], cols: NDArray[np.int64], hops: int = 1
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The cell ``hops`` steps along the optimal path from each given cell."""
        ncols = self.shape[1]
        flat = rows * ncols + cols
        for _ in range(hops):
            flat = self.next_flat[flat]
        return flat // ncols, flat % ncols

    def path(self, start: tuple[int, int], max_len: int = 100_000) -> list[tuple[int, int]]:
        """The recorded optimal path of cells from ``start`` to the destination."""
        ncols = self.shape[1]
        if not self.reachable[start]:
            return []
        flat = start[0] * ncols + start[1]
        goal = self.dest[0] * ncols + self.dest[1]
        out = [start]
        while flat != goal and len(out) < max_len:
            flat = int(self.next_flat[flat])
            out.append((flat // ncols, flat % ncols))
        return out
