"""Group geometry: convex hulls, groups built from DBSCAN labels, and group space."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sango_grouping.config import GroupingError
from sango_grouping.groups import (
    Group,
    convex_hull,
    distance_to_hull,
    distances_to_hull,
    groups_from_labels,
    point_in_group_space,
)


def make_group(hull) -> Group:
    return Group(
        id=0,
        members=(0,),
        core=(0,),
        boundary=(),
        centroid=(0.0, 0.0),
        radius_m=0.0,
        hull=np.array(hull, dtype=float),
        last_seen_s=0.0,
        visible=True,
    )


def cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def test_hull_of_square_drops_interior_edge_and_duplicate_points():
    pts = [[0, 0], [2, 0], [2, 2], [0, 2], [1, 1], [1, 0], [2, 2]]
    hull = convex_hull(pts)
    assert {tuple(v) for v in hull.tolist()} == {(0, 0), (2, 0), (2, 2), (0, 2)}
    assert all(cross(hull[i - 2], hull[i - 1], hull[i]) > 0 for i in range(len(hull)))


@pytest.mark.parametrize(
    ("points", "expected"),
    [
        ([[1.0, 2.0]], [[1.0, 2.0]]),
        ([[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]], [[1.0, 2.0]]),
        ([[3.0, 0.0], [1.0, 0.0]], [[1.0, 0.0], [3.0, 0.0]]),
        ([[2.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),
        ([[0.0, 2.0], [0.0, 0.0], [0.0, 1.0]], [[0.0, 0.0], [0.0, 1.0], [0.0, 2.0]]),
        ([[2.0, 2.0], [0.0, 0.0], [1.0, 1.0]], [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
    ],
)
def test_degenerate_hulls_are_the_distinct_points_in_line_order(points, expected):
    np.testing.assert_array_equal(convex_hull(points), expected)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(-20, 20), st.integers(-20, 20)).map(lambda p: (p[0] / 4, p[1] / 4)),
        min_size=1,
        max_size=25,
    )
)
def test_hull_is_convex_and_contains_every_point(points):
    hull = convex_hull(points)
    distinct = sorted(set(points))
    # Quarter-metre coordinates: these cross products are exact.
    collinear = all(cross(distinct[0], distinct[-1], p) == 0 for p in distinct)
    if collinear:
        np.testing.assert_array_equal(hull, np.array(distinct))
    else:
        assert {tuple(v) for v in hull.tolist()} <= set(points)
        turns = [cross(hull[i - 2], hull[i - 1], hull[i]) for i in range(len(hull))]
        assert len(hull) >= 3 and all(t > 0 for t in turns), "strictly convex, anticlockwise"
    for p in points:
        assert distance_to_hull(p, hull) <= 1e-12


TRIANGLE = [[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]]


@pytest.mark.parametrize(
    ("xy", "margin_m", "inside"),
    [
        ((1.0, 1.0), 0.0, True),  # inside
        ((0.0, 0.0), 0.0, True),  # a vertex
        ((2.0, 0.0), 0.0, True),  # on an edge
        ((2.0, 1.5), 0.0, True),  # on the hypotenuse
        ((2.0, -0.5), 0.0, False),
        ((2.0, -0.5), 0.5, True),
        ((2.0, -0.5), 0.49, False),
        ((-0.3, -0.4), 0.5, True),  # 0.5 from the corner
        ((-0.3, -0.4), 0.45, False),
        ((2.6, 1.8), 0.6, True),  # 0.6 beyond the hypotenuse
        ((2.6, 1.8), 0.59, False),
    ],
)
def test_point_in_triangle_space(xy, margin_m, inside):
    assert point_in_group_space(xy, make_group(TRIANGLE), margin_m) is inside


def test_triangle_orientation_does_not_matter():
    assert point_in_group_space((1.0, 1.0), make_group(TRIANGLE[::-1]))


SEGMENT = [[0.0, 0.0], [2.0, 0.0]]


@pytest.mark.parametrize(
    ("hull", "xy", "margin_m", "inside"),
    [
        (SEGMENT, (1.0, 0.0), 0.0, True),  # on the segment
        (SEGMENT, (1.0, 0.3), 0.0, False),  # a segment has no inside
        (SEGMENT, (1.0, 0.3), 0.3, True),
        (SEGMENT, (1.0, -0.3), 0.29, False),
        (SEGMENT, (3.0, 0.0), 0.0, False),  # on the line, beyond the end
        (SEGMENT, (2.6, 0.8), 1.0, True),  # 1.0 from the end point
        (SEGMENT, (2.6, 0.8), 0.99, False),
        ([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], (3.0, 0.0), 0.0, False),  # collinear hull
        ([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], (1.5, 0.2), 0.25, True),
        ([[1.0, 1.0]], (1.0, 1.0), 0.0, True),  # a single point
        ([[1.0, 1.0]], (1.3, 1.4), 0.5, True),
        ([[1.0, 1.0]], (1.3, 1.4), 0.49, False),
    ],
)
def test_point_in_degenerate_group_space(hull, xy, margin_m, inside):
    assert point_in_group_space(xy, make_group(hull), margin_m) is inside


@pytest.mark.parametrize(
    ("xy", "margin_m", "name"),
    [
        ((0.0, 0.0), -0.1, "margin_m"),
        ((0.0, 0.0), float("nan"), "margin_m"),
        ((0.0, np.nan), 0.0, "xy"),
        ((0.0, 0.0, 0.0), 0.0, "xy"),
    ],
)
def test_group_space_rejects_bad_arguments(xy, margin_m, name):
    with pytest.raises(ValueError, match=name):
        point_in_group_space(xy, make_group(TRIANGLE), margin_m)


def test_groups_from_labels_splits_core_and_boundary():
    # Three collinear people 1 m apart with eps 1.5, min_samples 3: the middle one is core.
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [9.0, 9.0]])
    labels = np.array([0, 0, 0, -1])
    core = np.array([False, True, False, False])
    (group,) = groups_from_labels(xy, labels, core, [10, 11, 12, 13], t_s=4.0)
    assert group.members == (10, 11, 12)
    assert group.core == (11,)
    assert group.boundary == (10, 12)
    assert group.centroid == (1.0, 0.0)
    assert group.radius_m == 1.0
    np.testing.assert_array_equal(group.hull, xy[:3])
    assert group.last_seen_s == 4.0 and group.visible


def test_groups_from_labels_orders_by_label_and_members_by_id():
    xy = np.array([[5.0, 5.0], [0.0, 0.0], [5.0, 6.0], [0.0, 1.0]])
    labels = np.array([1, 0, 1, 0])
    groups = groups_from_labels(xy, labels, np.ones(4, bool), [7, 3, 1, 9], t_s=0.0)
    assert [g.id for g in groups] == [0, 1]
    assert [g.members for g in groups] == [(3, 9), (1, 7)]
    assert groups[1].centroid == (5.0, 5.5)


def reference_groups(xy, labels, core, ids, t_s):
    """The per-cluster numpy construction the compiled kernel replaced."""
    out = []
    for label in sorted(set(labels.tolist()) - {-1}):
        rows = np.flatnonzero(labels == label)
        rows = rows[np.argsort(ids[rows], kind="stable")]
        pts = xy[rows]
        hull = convex_hull(pts)
        if hull.shape[0] == 1:
            centre, radius = hull[0], 0.0
        else:
            centre = pts.mean(axis=0)
            radius = float(np.hypot(*(pts - centre).T).max())
        out.append(
            (
                label,
                tuple(ids[rows].tolist()),
                tuple(ids[rows][core[rows]].tolist()),
                (float(centre[0]), float(centre[1])),
                radius,
                hull,
                t_s,
            )
        )
    return out


coords = st.integers(-40, 40).map(lambda v: v / 8)  # a coarse lattice: duplicates and ties


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(coords, coords, st.integers(-1, 3), st.booleans()), min_size=0, max_size=25
    ),
    st.randoms(use_true_random=False),
)
def test_groups_from_labels_matches_the_numpy_reference_exactly(rows, rnd):
    """Hull, centroid and radius are bit-identical to the numpy construction, also with
    duplicates, collinear members, single members and shuffled person ids."""
    xy = np.array([(x, y) for x, y, _, _ in rows], dtype=float).reshape(-1, 2)
    xy = xy + 0.1  # non-dyadic values, so the mean rounds
    labels = np.array([lab for *_, lab, _ in rows], dtype=np.int64)
    core = np.array([c for *_, c in rows], dtype=bool)
    ids = np.array(rnd.sample(range(100), len(rows)), dtype=np.int64)
    got = groups_from_labels(xy, labels, core, ids, t_s=2.5)
    ref = reference_groups(xy, labels, core, ids, 2.5)
    assert len(got) == len(ref)
    for g, (label, members, core_ids, centre, radius, hull, t) in zip(got, ref, strict=True):
        assert (g.id, g.members, g.core, g.centroid, g.radius_m) == (
            label,
            members,
            core_ids,
            centre,
            radius,
        )
        assert g.boundary == tuple(m for m in members if m not in core_ids)
        np.testing.assert_array_equal(g.hull, hull)
        assert not g.hull.flags.writeable and g.last_seen_s == t and g.visible


def test_coincident_members_have_zero_radius():
    xy = np.full((3, 2), 0.1)
    (group,) = groups_from_labels(xy, [0, 0, 0], [True] * 3, [0, 1, 2], t_s=0.0)
    assert group.radius_m == 0.0
    assert group.centroid == (0.1, 0.1)
    assert group.hull.shape == (1, 2)


def test_no_clusters_no_groups():
    assert groups_from_labels(np.empty((0, 2)), [], [], [], t_s=0.0) == []
    assert groups_from_labels([[0.0, 0.0]], [-1], [False], [0], t_s=0.0) == []


def test_group_is_frozen_with_read_only_hull_and_compares_without_it():
    group = make_group(TRIANGLE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        group.id = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        group.hull[0, 0] = 1.0
    other = dataclasses.replace(group, hull=np.zeros((1, 2)))
    assert other == group and hash(other) == hash(group)
    assert dataclasses.replace(group, id=1) != group


def test_group_rejects_bad_hull_shape():
    with pytest.raises(GroupingError, match="hull"):
        make_group([[0.0, 0.0, 0.0]])


def test_vectorised_hull_distance_matches_the_scalar_one() -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(-4, 4, (300, 2))
    for k in (1, 2, 3, 5):
        hull = rng.uniform(-2, 2, (k, 2))
        if k >= 3:  # a convex polygon in counter-clockwise order
            c = hull.mean(axis=0)
            hull = hull[np.argsort(np.arctan2(*(hull - c).T[::-1]))]
        want = np.array([distance_to_hull(p, hull) for p in pts])
        np.testing.assert_allclose(distances_to_hull(pts, hull), want, atol=1e-12)
