"""DBSCAN on people positions: a fast path (numba / scipy) and the scikit-learn reference.

Both return ``(labels, core_mask)``: int64 labels with -1 for noise, and a bool mask of core
samples. The fast path follows scikit-learn's definition exactly (the point itself counts
towards ``min_samples``, neighbours are at distance ``<= eps``) and numbers clusters the way
scikit-learn does, in order of their lowest-index core point, giving a border point the
lowest-numbered cluster that reaches it. Only the cluster of a border point reachable from two
clusters is not part of the contract.
"""

import math
import numbers

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from sango_grouping.config import GroupingError

DENSE_MAX_N = 64
"""Up to this many points the fast path is a compiled dense pass over all pairs, above it a k-d
tree (memory linear in the number of points and neighbour pairs)."""

Labels = NDArray[np.int64]
CoreMask = NDArray[np.bool_]
_Pairs = tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]
"""Neighbour pairs as (src, dst), listed in both directions, and each point's neighbour count
(itself included)."""


def dbscan(points: ArrayLike, eps: float, min_samples: int) -> tuple[Labels, CoreMask]:
    """Cluster (n, d) `points` with DBSCAN; the same partition as scikit-learn's, much faster.

    Raises `GroupingError` (a `ValueError`) naming the parameter for eps <= 0, min_samples < 1,
    or `points` that are not a finite (n, d) array. An empty input gives empty outputs.
    """
    return dbscan_checked(_check_inputs(points, eps, min_samples), float(eps), int(min_samples))


def dbscan_checked(
    pts: NDArray[np.float64], eps: float, min_samples: int
) -> tuple[Labels, CoreMask]:
    """`dbscan` of inputs already checked: a finite float64 (n, d) array, eps > 0 and
    min_samples >= 1 (the tracker's per-step call, whose config was validated once)."""
    n = pts.shape[0]
    if n == 0:
        return np.empty(0, np.int64), np.empty(0, np.bool_)
    if n <= DENSE_MAX_N:
        return dense_dbscan(np.ascontiguousarray(pts), float(eps), int(min_samples))
    # Neighbour pairs in both directions.
    src, dst, n_neighbours = _tree_neighbour_pairs(pts, float(eps))
    core = n_neighbours >= min_samples
    return _label_clusters(n, src, dst, core), core


def dbscan_sklearn(points: ArrayLike, eps: float, min_samples: int) -> tuple[Labels, CoreMask]:
    """The reference: `sklearn.cluster.DBSCAN` with the same signature and checks as `dbscan`."""
    pts = _check_inputs(points, eps, min_samples)
    n = pts.shape[0]
    labels = np.full(n, -1, np.int64)
    core = np.zeros(n, np.bool_)
    if n == 0:
        return labels, core
    # Imported here: scikit-learn takes about a second to import and only the reference needs it.
    from sklearn.cluster import DBSCAN

    model = DBSCAN(eps=float(eps), min_samples=int(min_samples)).fit(pts)
    labels[:] = model.labels_
    core[model.core_sample_indices_] = True
    return labels, core


def _check_inputs(points: ArrayLike, eps: float, min_samples: int) -> NDArray[np.float64]:
    if isinstance(min_samples, bool) or not isinstance(min_samples, numbers.Integral):
        raise GroupingError(f"min_samples must be an integer, got {min_samples!r}")
    if min_samples < 1:
        raise GroupingError(f"min_samples must be >= 1, got {min_samples}")
    if isinstance(eps, bool) or not isinstance(eps, numbers.Real):
        raise GroupingError(f"eps must be a number, got {eps!r}")
    if not (math.isfinite(float(eps)) and eps > 0):
        raise GroupingError(f"eps must be finite and > 0, got {eps!r}")
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise GroupingError(f"points must be an (n, d) array of numbers: {exc}") from exc
    if pts.ndim == 1 and pts.size == 0:
        pts = pts.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] < 1:
        raise GroupingError(f"points must have shape (n, d) with d >= 1, got {pts.shape}")
    if not np.isfinite(pts).all():
        raise GroupingError("points must be finite; drop NaN/inf rows before clustering")
    return pts


@njit(cache=True, nogil=True)
def dense_dbscan(
    pts: NDArray[np.float64], eps: float, min_samples: int
) -> tuple[Labels, CoreMask]:
    """Small n: all pairwise distances, then clusters grown from core points in index order.

    Squared distances are summed dimension by dimension and compared with eps**2, the same
    arithmetic as scikit-learn's k-d tree, so points exactly eps apart are neighbours in both.
    Each point counts itself. Growing a cluster from every not yet labelled core point in index
    order numbers clusters by their lowest-index core point and gives a border point the
    first, i.e. lowest-numbered, cluster that reaches it: the contract of `dbscan`.
    """
    n, dim = pts.shape
    eps2 = eps * eps
    near = np.zeros((n, n), dtype=np.bool_)
    count = np.zeros(n, dtype=np.int64)
    for i in range(n):
        for j in range(n):
            d2 = 0.0
            for k in range(dim):
                diff = pts[i, k] - pts[j, k]
                d2 += diff * diff
            if d2 <= eps2:
                near[i, j] = True
                count[i] += 1
    core = count >= min_samples
    labels = np.full(n, -1, dtype=np.int64)
    stack = np.empty(n, dtype=np.int64)
    cluster = 0
    for i in range(n):
        if not core[i] or labels[i] >= 0:
            continue
        labels[i] = cluster
        top = 0
        stack[top] = i
        top += 1
        while top:
            top -= 1
            p = stack[top]
            for j in range(n):
                if near[p, j] and labels[j] < 0:
                    labels[j] = cluster
                    if core[j]:
                        stack[top] = j
                        top += 1
        cluster += 1
    return labels, core


NEAR_OK = 0
"""`near_dbscan` status: the rows were clustered."""

NEAR_FALLBACK = 1
"""`near_dbscan` status: nothing was clustered; the caller takes the numpy route, because
more than `DENSE_MAX_N` people are near or because an offset or a weighted velocity is so
large or so small that numpy's arithmetic on it could warn (overflow, underflow)."""

_SAFE_MIN = 2.0**-400
_SAFE_MAX = 2.0**400


def near_dbscan(
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    agent_x: float,
    agent_y: float,
    vicinity: float,
    velocity: int,
    weight: float,
    eps: float,
    min_samples: int,
) -> NDArray[np.int64]:
    """The tracker's per-step selection and clustering in one compiled call.

    Keeps the rows of `pos` (C-contiguous (n, 2)) that are finite (and whose `vel` row is, for
    `velocity` 1) and within `vicinity` of the agent, and clusters them as `dbscan_checked`
    does on the positions (`velocity` 0), on positions and `weight` * `vel` (1), or on
    positions and zero velocities (2). Returns ``[status, dropped, n, n_clusters, rows (n),
    labels (n), core (n)]``; with status `NEAR_FALLBACK` only the first two are meaningful.
    """
    return _near_dense_dbscan(
        pos, vel, agent_x, agent_y, vicinity, velocity, weight, eps, min_samples, DENSE_MAX_N
    )


@njit(cache=True, nogil=True, inline="always")
def _unsafe(v: float) -> bool:
    """Whether numpy's arithmetic giving or taking `v` might set an FP error flag (overflow,
    underflow, invalid): `v` is not finite, or is not 0 and outside [2**-400, 2**400], where
    sums, products and hypots of such values stay normal."""
    return v != 0.0 and not (_SAFE_MIN <= abs(v) <= _SAFE_MAX)


@njit(cache=True, nogil=True)
def _near_dense_dbscan(
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    agent_x: float,
    agent_y: float,
    vicinity: float,
    velocity: int,
    weight: float,
    eps: float,
    min_samples: int,
    dense_max_n: int,
) -> NDArray[np.int64]:
    """`near_dbscan` with the dense limit as an argument. The offsets, their `math.hypot`
    (the libm function `np.hypot` calls) and the features are those of the numpy route, so
    the rows and labels are identical."""
    n = pos.shape[0]
    rows = np.empty(n, dtype=np.int64)
    dropped = 0
    m = 0
    risky = False
    for i in range(n):
        x = pos[i, 0]
        y = pos[i, 1]
        if not (np.isfinite(x) and np.isfinite(y)):
            dropped += 1
            continue
        if velocity == 1 and not (np.isfinite(vel[i, 0]) and np.isfinite(vel[i, 1])):
            dropped += 1
            continue
        dx = x - agent_x
        dy = y - agent_y
        if _unsafe(dx) or _unsafe(dy):
            risky = True
        if math.hypot(dx, dy) <= vicinity:
            rows[m] = i
            m += 1
    if risky or m > dense_max_n:
        out = np.zeros(4, dtype=np.int64)
        out[0] = NEAR_FALLBACK
        out[1] = dropped
        return out
    dim = 2 if velocity == 0 else 4
    features = np.empty((m, dim))
    for j in range(m):
        r = rows[j]
        features[j, 0] = pos[r, 0]
        features[j, 1] = pos[r, 1]
        for d in range(2, dim):
            if velocity == 1:
                v = vel[r, d - 2]
                if v != 0.0 and weight != 0.0 and (_unsafe(v) or _unsafe(weight)):
                    out = np.zeros(4, dtype=np.int64)
                    out[0] = NEAR_FALLBACK
                    out[1] = dropped
                    return out
                features[j, d] = weight * v
            else:
                features[j, d] = weight * 0.0
    out = np.empty(4 + 3 * m, dtype=np.int64)
    out[0] = NEAR_OK
    out[1] = dropped
    out[2] = m
    out[3] = 0
    if m == 0:
        return out
    labels, core = dense_dbscan(features, eps, min_samples)
    n_clusters = 0
    for j in range(m):
        out[4 + j] = rows[j]
        out[4 + m + j] = labels[j]
        out[4 + 2 * m + j] = 1 if core[j] else 0
        n_clusters = max(n_clusters, labels[j] + 1)
    out[3] = n_clusters
    return out


def _tree_neighbour_pairs(pts: NDArray[np.float64], eps: float) -> _Pairs:
    n = pts.shape[0]
    pairs = cKDTree(pts, balanced_tree=False, compact_nodes=False).query_pairs(
        eps, output_type="ndarray"
    )
    src = pairs.ravel()
    dst = pairs[:, ::-1].ravel()
    return src, dst, np.bincount(src, minlength=n) + 1


def _label_clusters(
    n: int, src: NDArray[np.intp], dst: NDArray[np.intp], core: CoreMask
) -> Labels:
    core_src = core[src]
    core_dst = core[dst]
    root = _min_index_components(n, src[core_src & core_dst], dst[core_src & core_dst])
    # owner: the root (lowest index) of the cluster a point joins, n for noise. A border point
    # joins the cluster with the lowest root among its core neighbours, as sklearn's in-order
    # expansion does.
    owner = np.where(core, root, n)
    to_core = core_dst & ~core_src
    np.minimum.at(owner, src[to_core], root[dst[to_core]])
    # Numbering roots in index order numbers clusters the way sklearn does.
    is_root = np.zeros(n + 1, np.int64)
    is_root[owner] = 1
    is_root[n] = 0
    number = np.cumsum(is_root) - 1
    number[n] = -1
    return number[owner]


def _min_index_components(
    n: int, src: NDArray[np.intp], dst: NDArray[np.intp]
) -> NDArray[np.intp]:
    """Label each node with the lowest node index of its connected component.

    Edges must be listed in both directions. Each round hooks the parent of every edge's
    source onto the other end's parent if that is lower, then jumps pointers twice. Parents
    stay in the node's component and only decrease, and a round that changes nothing leaves
    every edge with equal parents, so the loop ends with each component pointing at its lowest
    index; it takes a handful of rounds on crowd graphs. (scipy's csgraph costs ~150 us a call
    in validation alone, more than the whole small-n DBSCAN.)
    """
    parent = np.arange(n)
    while True:
        parent_src = parent[src]
        parent_dst = parent[dst]
        lower = parent_dst < parent_src
        if not lower.any():
            return parent
        np.minimum.at(parent, parent_src[lower], parent_dst[lower])
        parent = parent[parent][parent]
