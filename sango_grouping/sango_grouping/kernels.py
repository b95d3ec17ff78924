"""Compiled geometry of DBSCAN clusters (numba, cached on disk after the first compile).

A step has a handful of clusters of a few people each; in numpy the per-cluster work was
call overhead (about 40 us a cluster). `cluster_geometry` does every cluster in one pass with
the same arithmetic as the Python reference `groups.convex_hull` and the mean/radius of
`groups_from_labels`, so results are bit-identical (tested against that reference).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def _cross(ox: float, oy: float, ax: float, ay: float, bx: float, by: float) -> float:
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@njit(cache=True, nogil=True)
def _chain(px: np.ndarray, py: np.ndarray, order: np.ndarray, out: np.ndarray) -> int:
    """Andrew's half chain over the points in ``order``: keeps strict left turns only.
    Writes indices into ``out`` and returns their count."""
    m = 0
    for j in order:
        while (
            m >= 2
            and _cross(
                px[out[m - 2]], py[out[m - 2]], px[out[m - 1]], py[out[m - 1]], px[j], py[j]
            )
            <= 0
        ):
            m -= 1
        out[m] = j
        m += 1
    return m


@njit(cache=True, nogil=True)
def _hull(x: np.ndarray, y: np.ndarray, dst: np.ndarray, start: int) -> int:
    """Convex hull of the points (x, y) as `groups.convex_hull` builds it, written to
    ``dst[start:]``; returns the number of vertices."""
    n = x.shape[0]
    # Lexicographic (x, y) insertion sort: clusters are small.
    idx = np.arange(n)
    for a in range(1, n):
        v = idx[a]
        b = a - 1
        while b >= 0 and (x[idx[b]] > x[v] or (x[idx[b]] == x[v] and y[idx[b]] > y[v])):
            idx[b + 1] = idx[b]
            b -= 1
        idx[b + 1] = v
    # Merge exact duplicates.
    px = np.empty(n)
    py = np.empty(n)
    k = 0
    for q in idx:
        if k == 0 or x[q] != px[k - 1] or y[q] != py[k - 1]:
            px[k] = x[q]
            py[k] = y[q]
            k += 1
    if k <= 2:
        for j in range(k):
            dst[start + j, 0] = px[j]
            dst[start + j, 1] = py[j]
        return k
    chain = np.empty(k, dtype=np.int64)
    lower = _chain(px, py, np.arange(k), chain)
    ring = np.empty(2 * k, dtype=np.int64)
    ring[: lower - 1] = chain[: lower - 1]
    upper = _chain(px, py, np.arange(k - 1, -1, -1), chain)
    ring[lower - 1 : lower - 1 + upper - 1] = chain[: upper - 1]
    m = lower - 1 + upper - 1
    if m < 3:
        for j in range(k):
            dst[start + j, 0] = px[j]
            dst[start + j, 1] = py[j]
        return k
    for j in range(m):
        dst[start + j, 0] = px[ring[j]]
        dst[start + j, 1] = py[ring[j]]
    return m


@njit(cache=True, nogil=True)
def cluster_geometry(
    xy: np.ndarray, labels: np.ndarray, ids: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every cluster (label >= 0) of the rows of ``xy``.

    Returns ``rows`` (the clustered rows by label, then id), ``starts`` (cluster c is
    ``rows[starts[c]:starts[c + 1]]``), ``centroid`` (c, 2), ``radius`` (c,), and the hulls
    ``hull_xy`` with ``hull_starts`` (cluster c's hull is ``hull_xy[hull_starts[c]:...]``).
    """
    clustered = np.flatnonzero(labels >= 0)
    by_id = clustered[np.argsort(ids[clustered], kind="mergesort")]
    rows = by_id[np.argsort(labels[by_id], kind="mergesort")]
    m = rows.shape[0]
    n_c = 0
    for j in range(m):
        if j == 0 or labels[rows[j]] != labels[rows[j - 1]]:
            n_c += 1
    starts = np.empty(n_c + 1, dtype=np.int64)
    c = 0
    for j in range(m):
        if j == 0 or labels[rows[j]] != labels[rows[j - 1]]:
            starts[c] = j
            c += 1
    starts[n_c] = m
    centroid = np.empty((n_c, 2))
    radius = np.empty(n_c)
    hull_xy = np.empty((m, 2))
    hull_starts = np.empty(n_c + 1, dtype=np.int64)
    h = 0
    for c in range(n_c):
        a, b = starts[c], starts[c + 1]
        x = xy[rows[a:b], 0]
        y = xy[rows[a:b], 1]
        hull_starts[c] = h
        nv = _hull(x, y, hull_xy, h)
        if nv == 1:
            # Coincident members: the point itself, not a rounded mean of equal numbers.
            cx = hull_xy[h, 0]
            cy = hull_xy[h, 1]
            r = 0.0
        else:
            sx = 0.0
            sy = 0.0
            for j in range(b - a):
                sx += x[j]
                sy += y[j]
            cx = sx / (b - a)
            cy = sy / (b - a)
            r = 0.0
            for j in range(b - a):
                r = max(r, math.hypot(x[j] - cx, y[j] - cy))
        centroid[c, 0] = cx
        centroid[c, 1] = cy
        radius[c] = r
        h += nv
    hull_starts[n_c] = h
    return rows, starts, centroid, radius, hull_xy[:h], hull_starts
