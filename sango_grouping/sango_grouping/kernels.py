"""Compiled geometry of DBSCAN clusters (numba, cached on disk after the first compile).

A step has a handful of clusters of a few people each; in numpy the per-cluster work was
call overhead (about 40 us a cluster). `cluster_geometry` does every cluster in one pass with
the same arithmetic as the Python reference `groups.convex_hull` and the mean/radius of
`groups_from_labels`, so results are bit-identical (tested against that reference).
`tracker_clusters` runs it for `GroupTracker` on what `dbscan.near_dbscan` clustered and packs
the groups, with their centroid distances to the remembered ones, into three arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_SAFE_MIN = 2.0**-400
_SAFE_MAX = 2.0**400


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
    Rounding in the cross products of nearly collinear (or huge) points can leave a hull
    with more vertices than its cluster has points (as the reference's); they are all kept.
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
    # Rounding in the cross products of nearly collinear (or huge) points can make the two
    # chains keep up to 2k - 2 vertices of k points, so a hull can have more rows than points.
    hull_xy = np.empty((2 * m, 2))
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


@njit(cache=True, nogil=True)
def tracker_clusters(
    pos: np.ndarray, near: np.ndarray, known_xy: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`cluster_geometry` of the people `dbscan.near_dbscan` clustered, packed for the tracker,
    and the centroid distances to the remembered groups' centroids ``known_xy`` (k, 2).

    ``near`` is `near_dbscan`'s result (status `NEAR_OK`) for the positions ``pos``. Returns
    ``ints``: ``[unsafe, n_c, starts (n_c + 1), n_core (n_c), hull_starts (n_c + 1), members
    (m), split (m)]``, where cluster c's members are ``members[starts[c]:starts[c + 1]]`` and
    ``split`` holds the same block with the core members first (``n_core[c]`` of them), both
    in member order; ``floats``: ``[centroid (2 n_c), radius (n_c), distance (n_c * k)]``,
    distances row by row as ``np.hypot`` of the centroid differences gives them; and the
    hulls. ``unsafe`` is 1 when a centroid difference is so large or small (or not finite)
    that numpy's arithmetic on it could warn, so the caller computes the distances in numpy.
    """
    n = near[2]
    rows = near[4 : 4 + n].copy()
    labels = near[4 + n : 4 + 2 * n].copy()
    core = near[4 + 2 * n : 4 + 3 * n]
    xy = np.empty((n, 2))
    for j in range(n):
        xy[j, 0] = pos[rows[j], 0]
        xy[j, 1] = pos[rows[j], 1]
    order, starts, centroid, radius, hull_xy, hull_starts = cluster_geometry(xy, labels, rows)
    n_c = starts.shape[0] - 1
    m = order.shape[0]
    k = known_xy.shape[0]
    ints = np.empty(4 + 3 * n_c + 2 * m, dtype=np.int64)
    ints[0] = 0
    ints[1] = n_c
    ints[2 : 3 + n_c] = starts
    ints[3 + 2 * n_c : 4 + 3 * n_c] = hull_starts
    mo = 4 + 3 * n_c
    so = mo + m
    for c in range(n_c):
        a = starts[c]
        b = starts[c + 1]
        n_core = 0
        for j in range(a, b):
            ints[mo + j] = rows[order[j]]
            if core[order[j]]:
                n_core += 1
        ints[3 + n_c + c] = n_core
        front = so + a
        back = so + a + n_core
        for j in range(a, b):
            if core[order[j]]:
                ints[front] = rows[order[j]]
                front += 1
            else:
                ints[back] = rows[order[j]]
                back += 1
    floats = np.empty(3 * n_c + n_c * k)
    for c in range(n_c):
        floats[2 * c] = centroid[c, 0]
        floats[2 * c + 1] = centroid[c, 1]
        floats[2 * n_c + c] = radius[c]
        for q in range(k):
            dx = centroid[c, 0] - known_xy[q, 0]
            dy = centroid[c, 1] - known_xy[q, 1]
            if _unsafe(dx) or _unsafe(dy):
                ints[0] = 1
            floats[3 * n_c + c * k + q] = math.hypot(dx, dy)
    return ints, floats, hull_xy


@njit(cache=True, nogil=True, inline="always")
def _unsafe(v: float) -> bool:
    """Whether numpy's arithmetic giving or taking `v` might set an FP error flag (as
    `dbscan._unsafe`): `v` is not finite, or is not 0 and outside [2**-400, 2**400]."""
    return v != 0.0 and not (_SAFE_MIN <= abs(v) <= _SAFE_MAX)
