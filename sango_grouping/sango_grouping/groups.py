"""Groups of people: the `Group` record, its geometry from DBSCAN labels, and group space."""

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sango_grouping.config import GroupingError
from sango_grouping.kernels import cluster_geometry

ON_EDGE_TOLERANCE_M = 1e-9
"""Slack for `point_in_group_space`, so a point on the hull boundary counts as inside despite
rounding."""


@dataclass(frozen=True)
class Group:
    """A group of people found by DBSCAN; `GroupTracker` keeps its `id` stable over steps."""

    id: int
    """Stable across steps while the tracker matches the group."""

    members: tuple[int, ...]
    """Indices of the people, i.e. rows of the positions passed to `GroupTracker.update`
    (stable person ids), ascending."""

    core: tuple[int, ...]
    """Members that are DBSCAN core samples, ascending."""

    boundary: tuple[int, ...]
    """Members that are not core samples (DBSCAN border points), ascending."""

    centroid: tuple[float, float]
    """Mean member position (m)."""

    radius_m: float
    """Largest distance from a member to the centroid; 0 for coincident points."""

    hull: NDArray[np.float64] = field(compare=False)
    """(k, 2) convex hull of the member positions, vertices counter-clockwise; for one or two
    distinct positions, or collinear ones, the distinct positions in order along the line.
    Stored as a read-only copy and left out of ==, which the other fields decide."""

    last_seen_s: float
    """Sim time (s) of the last step the group was clustered."""

    visible: bool
    """False when the group is remembered but was not clustered in the latest step."""

    def __post_init__(self) -> None:
        h = self.hull
        if (
            isinstance(h, np.ndarray)
            and h.dtype == np.float64
            and h.ndim == 2
            and h.shape[1] == 2
            and not h.flags.writeable
        ):
            return  # already a read-only (k, 2) copy, e.g. from dataclasses.replace
        hull = np.array(self.hull, dtype=np.float64)
        if hull.size == 0:
            hull = hull.reshape(0, 2)
        if hull.ndim != 2 or hull.shape[1] != 2:
            raise GroupingError(f"hull must have shape (k, 2), got {hull.shape}")
        hull.setflags(write=False)
        object.__setattr__(self, "hull", hull)


def with_changes(group: Group, *, id: int | None = None, visible: bool | None = None) -> Group:
    """`group` with another `id` or `visible` flag: `dataclasses.replace` for the tracker's
    per-step path, where replace's field introspection cost more than the rest of a step."""
    return Group(
        group.id if id is None else id,
        group.members,
        group.core,
        group.boundary,
        group.centroid,
        group.radius_m,
        group.hull,
        group.last_seen_s,
        group.visible if visible is None else visible,
    )


def stored_group(
    id: int,
    members: tuple[int, ...],
    core: tuple[int, ...],
    boundary: tuple[int, ...],
    centroid: tuple[float, float],
    radius_m: float,
    hull: NDArray[np.float64],
    last_seen_s: float,
    visible: bool,
) -> Group:
    """`Group(...)` of fields already as a `Group` stores them (`hull` a read-only (k, 2)
    float64 array), without the dataclass `__init__` and its checks: the per-step path."""
    group = object.__new__(Group)
    group.__dict__.update(
        id=id,
        members=members,
        core=core,
        boundary=boundary,
        centroid=centroid,
        radius_m=radius_m,
        hull=hull,
        last_seen_s=last_seen_s,
        visible=visible,
    )
    return group


def convex_hull(xy: ArrayLike) -> NDArray[np.float64]:
    """Convex hull of (n, 2) points, counter-clockwise, without collinear vertices.

    Duplicates are merged. With fewer than three distinct points, or when all are collinear,
    the distinct points are returned sorted (so in order along their line).
    """
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        return np.empty((0, 2))
    # Sorted by x, then y, duplicates merged (a Python set: far cheaper than np.unique for the
    # handful of members a group has).
    as_tuples = sorted({(float(x), float(y)) for x, y in pts.tolist()})
    distinct = np.array(as_tuples, dtype=np.float64).reshape(-1, 2)
    if distinct.shape[0] <= 2:
        return distinct
    # Andrew's monotone chain over the sorted points: lower half left to right, upper half
    # right to left, dropping every point that does not make a strict left turn.
    lower = _left_turn_chain(as_tuples)
    upper = _left_turn_chain(as_tuples[::-1])
    ring = lower[:-1] + upper[:-1]
    if len(ring) < 3:
        return distinct
    return np.array(ring)


def _left_turn_chain(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    chain: list[tuple[float, float]] = []
    for p in points:
        while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
            chain.pop()
        chain.append(p)
    return chain


def _cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def groups_from_labels(
    positions_xy: ArrayLike,
    labels: ArrayLike,
    core_mask: ArrayLike,
    person_ids: ArrayLike,
    t_s: float,
) -> list[Group]:
    """Build one visible `Group` per DBSCAN cluster, with the cluster label as provisional id.

    `positions_xy` (n, 2), `labels` and `core_mask` (n,) describe the clustered people and
    `person_ids` (n,) their ids (row indices in the tracker's input), which become members.
    """
    xy = np.asarray(positions_xy, dtype=np.float64).reshape(-1, 2)
    lab = np.asarray(labels, dtype=np.int64)
    core = np.asarray(core_mask, dtype=np.bool_)
    ids = np.asarray(person_ids, dtype=np.int64)
    if not (xy.shape[0] == lab.shape[0] == core.shape[0] == ids.shape[0]):
        raise GroupingError(
            "positions_xy, labels, core_mask and person_ids must have the same length, got "
            f"{xy.shape[0]}, {lab.shape[0]}, {core.shape[0]}, {ids.shape[0]}"
        )
    if not (lab >= 0).any():
        return []
    rows, starts, centroid, radius, hull_xy, hull_starts = cluster_geometry(
        np.ascontiguousarray(xy), lab, ids
    )
    hull_xy.setflags(write=False)  # every group's hull is a read-only view of this
    row_list = rows.tolist()
    id_list = ids.tolist()
    core_list = core.tolist()
    label_list = lab.tolist()
    centre = centroid.tolist()
    radii = radius.tolist()
    t = float(t_s)
    groups = []
    for c, (a, b) in enumerate(zip(starts[:-1].tolist(), starts[1:].tolist())):
        block = row_list[a:b]
        groups.append(
            stored_group(
                id=label_list[block[0]],
                members=tuple(id_list[r] for r in block),
                core=tuple(id_list[r] for r in block if core_list[r]),
                boundary=tuple(id_list[r] for r in block if not core_list[r]),
                centroid=(centre[c][0], centre[c][1]),
                radius_m=radii[c],
                hull=hull_xy[hull_starts[c] : hull_starts[c + 1]],
                last_seen_s=t,
                visible=True,
            )
        )
    return groups


def point_in_group_space(xy: ArrayLike, group: Group, margin_m: float = 0.0) -> bool:
    """Whether `xy` lies inside the group's hull grown by `margin_m` (m).

    True inside the hull or within `margin_m` of its boundary; a degenerate hull (one point,
    a segment, collinear points) has no inside, only the distance to it.
    """
    p = np.asarray(xy, dtype=np.float64)
    if p.shape != (2,) or not np.isfinite(p).all():
        raise GroupingError(f"xy must be a finite (2,) point, got {xy!r}")
    if (
        isinstance(margin_m, bool)
        or not isinstance(margin_m, numbers.Real)
        or not math.isfinite(margin_m)
        or margin_m < 0
    ):
        raise GroupingError(f"margin_m must be >= 0, got {margin_m!r}")
    return distance_to_hull(p, group.hull) <= margin_m + ON_EDGE_TOLERANCE_M


def distance_to_hull(xy: ArrayLike, hull: ArrayLike) -> float:
    """Distance (m) from `xy` to a convex polygon, 0 inside; for a degenerate hull (point,
    segment, collinear points) the distance to those points' span. Infinite for no vertices."""
    px, py = (float(v) for v in np.asarray(xy, dtype=np.float64).reshape(2))
    verts = np.asarray(hull, dtype=np.float64).reshape(-1, 2).tolist()
    k = len(verts)
    if k == 0:
        return math.inf
    if k == 1:
        return math.hypot(px - verts[0][0], py - verts[0][1])
    # Plain Python: a group hull has a handful of vertices, where numpy's per-call cost dominates.
    best = math.inf
    pos = neg = 0
    area2 = 0.0
    for i in range(k):
        ax, ay = verts[i]
        bx, by = verts[(i + 1) % k]
        ex, ey = bx - ax, by - ay
        tx, ty = px - ax, py - ay
        cross = ex * ty - ey * tx
        pos += cross >= 0
        neg += cross <= 0
        area2 += ax * by - bx * ay
        length2 = ex * ex + ey * ey
        along = (tx * ex + ty * ey) / length2 if length2 > 0 else 0.0
        along = min(1.0, max(0.0, along))
        best = min(best, math.hypot(tx - along * ex, ty - along * ey))
    if area2 != 0.0 and (pos == k or neg == k):
        return 0.0
    return best


def distances_to_hull(
    points: NDArray[np.float64], hull: NDArray[np.float64]
) -> NDArray[np.float64]:
    """`distance_to_hull` of many (n, 2) `points` at once, vectorised over the points."""
    k = hull.shape[0]
    if k == 1:
        return np.hypot(*(points - hull[0]).T)
    best = np.full(points.shape[0], np.inf)
    pos = np.zeros(points.shape[0], dtype=np.int64)
    neg = np.zeros_like(pos)
    area2 = 0.0
    for i in range(k):
        a, b = hull[i], hull[(i + 1) % k]
        e = b - a
        tx, ty = points[:, 0] - a[0], points[:, 1] - a[1]
        cross = e[0] * ty - e[1] * tx
        pos += cross >= 0
        neg += cross <= 0
        area2 += a[0] * b[1] - b[0] * a[1]
        length2 = float(e @ e)
        along = np.clip((tx * e[0] + ty * e[1]) / length2, 0.0, 1.0) if length2 > 0 else 0.0
        best = np.minimum(best, np.hypot(tx - along * e[0], ty - along * e[1]))
    if area2 != 0.0:
        best[(pos == k) | (neg == k)] = 0.0
    return best


def _doubled_area(verts: NDArray[np.float64]) -> float:
    x, y = verts[:, 0], verts[:, 1]
    return float((x * np.roll(y, -1) - np.roll(x, -1) * y).sum())
