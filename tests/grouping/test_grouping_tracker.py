"""GroupTracker: configuration checks, id matching, memory, filtering of the input."""

import dataclasses
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sango_grouping.config import GroupingConfig, GroupingError
from sango_grouping.tracker import GroupTracker

AGENT = np.zeros(2)
TRIO = np.array([[0.0, 0.0], [0.8, 0.0], [0.4, 0.7]])


def trio_at(x: float, y: float) -> np.ndarray:
    return TRIO + np.array([x, y])


def by_id(groups):
    return {g.id: g for g in groups}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("vicinity_m", 0.0),
        ("vicinity_m", -7.0),
        ("eps_m", 0.0),
        ("eps_m", -1.0),
        ("eps_m", float("nan")),
        ("min_samples", 0),
        ("min_samples", 2.0),
        ("forget_after_s", -0.1),
        ("velocity_weight_s", -1.0),
        ("match_distance_m", -1.0),
        ("backend", "cuda"),
        ("use_velocity", "yes"),
    ],
)
def test_config_rejects_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field) as info:
        GroupingConfig(**{field: value})
    assert isinstance(info.value, GroupingError)


def test_config_defaults_and_frozen():
    cfg = GroupingConfig()
    assert (cfg.vicinity_m, cfg.eps_m, cfg.min_samples, cfg.backend) == (7.0, 1.5, 3, "fast")
    assert cfg.forget_after_s == 2.0 and cfg.match_distance_m == 1.5 and not cfg.use_velocity
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.eps_m = 2.0  # type: ignore[misc]
    assert GroupingConfig(forget_after_s=0.0).forget_after_s == 0.0


def test_three_collinear_people_middle_core_ends_boundary():
    tracker = GroupTracker(GroupingConfig(eps_m=1.5, min_samples=3))
    (group,) = tracker.update([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], None, AGENT, 0.0)
    assert group.members == (0, 1, 2)
    assert group.core == (1,)
    assert group.boundary == (0, 2)
    assert group.centroid == (1.0, 0.0) and group.radius_m == 1.0
    assert group.visible and group.last_seen_s == 0.0


def test_ids_stay_with_moving_groups():
    tracker = GroupTracker()
    first = tracker.update(np.vstack([trio_at(-3, 2), trio_at(3, -2)]), None, AGENT, 0.0)
    ids = [g.id for g in first]
    assert len(set(ids)) == 2
    for step in range(1, 12):
        shift = 0.4 * step
        groups = tracker.update(
            np.vstack([trio_at(-3 + shift, 2), trio_at(3 - shift, -2)]), None, AGENT, 0.1 * step
        )
        assert [g.id for g in groups] == ids
        assert [g.members for g in groups] == [(0, 1, 2), (3, 4, 5)]


def test_ids_follow_centroids_when_people_are_renumbered():
    tracker = GroupTracker()
    left, right = tracker.update(np.vstack([trio_at(-3, 0), trio_at(3, 0)]), None, AGENT, 0.0)
    # Same groups 0.5 m further, listed after six people out of range: no shared index.
    people = np.vstack([np.full((6, 2), 50.0), trio_at(3.5, 0), trio_at(-2.5, 0)])
    groups = by_id(tracker.update(people, None, AGENT, 0.1))
    assert groups[left.id].members == (9, 10, 11)
    assert groups[right.id].members == (6, 7, 8)


def test_far_jump_without_shared_members_gets_a_new_id():
    tracker = GroupTracker()
    (old,) = tracker.update(trio_at(0, 0), None, AGENT, 0.0)
    groups = tracker.update(np.vstack([[[9.0, 9.0]] * 3, trio_at(2, 0)]), None, AGENT, 0.1)
    visible = [g for g in groups if g.visible]
    assert len(visible) == 1 and visible[0].id != old.id
    assert [g.id for g in groups if not g.visible] == [old.id]


def test_split_group_keeps_id_on_the_larger_part():
    tracker = GroupTracker(GroupingConfig(min_samples=2))
    line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]]
    (whole,) = tracker.update(line, None, AGENT, 0.0)
    apart = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [5.0, 0.0], [6.0, 0.0]]
    big, small = tracker.update(apart, None, AGENT, 0.1)
    assert big.id == whole.id and big.members == (0, 1, 2)
    assert small.id != whole.id and small.members == (3, 4)


def test_two_clusters_near_one_old_group_share_its_id_with_only_one():
    tracker = GroupTracker(GroupingConfig(match_distance_m=3.0))
    (old,) = tracker.update(trio_at(0, 0), None, AGENT, 0.0)
    # Both new trios are within match distance of the old centroid, with new person ids.
    people = np.vstack([[[9.0, 9.0]] * 3, trio_at(-2, 0), trio_at(1.5, 0)])
    groups = tracker.update(people, None, AGENT, 0.1)
    ids = [g.id for g in groups]
    assert len(ids) == 2 and len(set(ids)) == 2
    assert by_id(groups)[old.id].members == (6, 7, 8), "the nearer trio keeps the id"


def test_unseen_group_is_remembered_invisible_then_forgotten():
    tracker = GroupTracker(GroupingConfig(forget_after_s=2.0))
    (seen,) = tracker.update(trio_at(1, 1), None, AGENT, 10.0)
    for t in (10.5, 12.0):
        (remembered,) = tracker.update(np.empty((0, 2)), None, AGENT, t)
        assert remembered.id == seen.id and not remembered.visible
        assert remembered.last_seen_s == 10.0
        assert remembered.members == seen.members and remembered.centroid == seen.centroid
        np.testing.assert_array_equal(remembered.hull, seen.hull)
    assert tracker.update(np.empty((0, 2)), None, AGENT, 12.01) == []


def test_remembered_group_gets_its_id_back():
    tracker = GroupTracker()
    (seen,) = tracker.update(trio_at(1, 1), None, AGENT, 0.0)
    tracker.update(trio_at(20, 20), None, AGENT, 1.0)  # walked out of the vicinity
    (back,) = tracker.update(trio_at(1.2, 1), None, AGENT, 1.5)
    assert back.id == seen.id and back.visible and back.last_seen_s == 1.5


def test_group_out_of_view_stays_remembered_beside_visible_ones():
    tracker = GroupTracker()
    a, b = tracker.update(np.vstack([trio_at(-3, 0), trio_at(3, 0)]), None, AGENT, 0.0)
    groups = tracker.update(np.vstack([trio_at(-3, 0), trio_at(30, 0)]), None, AGENT, 0.5)
    assert [(g.id, g.visible) for g in groups] == [(a.id, True), (b.id, False)]


def test_current_and_previous():
    tracker = GroupTracker()
    assert tracker.current == [] and tracker.previous == []
    first = tracker.update(trio_at(0, 0), None, AGENT, 0.0)
    second = tracker.update(trio_at(0.5, 0), None, AGENT, 0.1)
    assert tracker.current == second and tracker.previous == first
    assert first[0].centroid != second[0].centroid
    tracker.current.clear()
    assert tracker.current == second, "the property returns a copy"


def test_people_beyond_vicinity_are_not_grouped():
    tracker = GroupTracker(GroupingConfig(vicinity_m=7.0))
    agent = np.array([10.0, 0.0])
    near = [[13.0, 0.0], [13.8, 0.0], [13.4, 0.7]]
    far = [[17.5, 0.0], [17.5, 0.8], [18.0, 0.4]]
    groups = tracker.update(np.array(near + far), None, agent, 0.0)
    assert [g.members for g in groups] == [(0, 1, 2)]
    # A trio cut by the vicinity circle loses the person outside it.
    cut = [[16.5, 0.0], [16.9, 0.5], [17.2, 0.0], [16.6, 0.9]]
    (group,) = tracker.update(np.array(cut), None, agent, 0.1)
    assert group.members == (0, 1, 3)


def test_non_finite_rows_are_dropped_counted_and_warned_once():
    tracker = GroupTracker()
    people = np.vstack([trio_at(0, 0), [[np.nan, 0.0], [np.inf, 1.0]], trio_at(4, 0)])
    with pytest.warns(RuntimeWarning, match="2 people") as record:
        groups = tracker.update(people, None, AGENT, 0.0)
    assert len([w for w in record if issubclass(w.category, RuntimeWarning)]) == 1
    assert tracker.dropped_nonfinite == 2
    assert [g.members for g in groups] == [(0, 1, 2), (5, 6, 7)]
    with pytest.warns(RuntimeWarning, match="1 people"):
        tracker.update([[np.nan, np.nan]], None, AGENT, 0.1)
    assert tracker.dropped_nonfinite == 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tracker.update(trio_at(0, 0), None, AGENT, 0.2)
    assert tracker.dropped_nonfinite == 3


def test_non_finite_velocity_counts_only_when_velocity_is_used():
    velocities = np.zeros((3, 2))
    velocities[1] = np.nan
    plain = GroupTracker()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        (group,) = plain.update(trio_at(0, 0), velocities, AGENT, 0.0)
    assert group.members == (0, 1, 2)
    moving = GroupTracker(GroupingConfig(use_velocity=True, min_samples=2))
    with pytest.warns(RuntimeWarning, match="1 people"):
        (group,) = moving.update(trio_at(0, 0), velocities, AGENT, 0.0)
    assert group.members == (0, 2) and moving.dropped_nonfinite == 1


@pytest.mark.parametrize("empty", [np.empty((0, 2)), [], np.empty(0)])
def test_empty_input_gives_no_groups(empty):
    tracker = GroupTracker()
    assert tracker.update(empty, None, AGENT, 0.0) == []
    assert tracker.update(empty, empty, AGENT, 0.1) == []


def test_velocity_separates_people_walking_apart():
    # Two files of three people 0.6 m apart, walking in opposite directions at 1.2 m/s.
    positions = np.array([[x, y] for y in (0.0, 0.6) for x in (0.0, 0.7, 1.4)])
    velocities = np.array([[1.2, 0.0]] * 3 + [[-1.2, 0.0]] * 3)
    still = GroupTracker(GroupingConfig())
    assert [g.members for g in still.update(positions, velocities, AGENT, 0.0)] == [
        (0, 1, 2, 3, 4, 5)
    ]
    walking = GroupTracker(GroupingConfig(use_velocity=True, velocity_weight_s=1.0))
    groups = walking.update(positions, velocities, AGENT, 0.0)
    assert [g.members for g in groups] == [(0, 1, 2), (3, 4, 5)]
    np.testing.assert_allclose([g.centroid for g in groups], [(0.7, 0.0), (0.7, 0.6)])
    # Without velocities the velocity term is zero: one group again (the other remembered).
    groups = walking.update(positions, None, AGENT, 0.1)
    assert [(len(g.members), g.visible) for g in groups] == [(6, True), (3, False)]


def test_sklearn_backend_gives_the_same_groups():
    rng = np.random.default_rng(5)
    people = rng.uniform(-6, 6, size=(60, 2))
    fast = GroupTracker(GroupingConfig(backend="fast")).update(people, None, AGENT, 0.0)
    reference = GroupTracker(GroupingConfig(backend="sklearn")).update(people, None, AGENT, 0.0)
    assert len(fast) > 1
    assert [(g.members, g.core) for g in fast] == [(g.members, g.core) for g in reference]


def test_reset_forgets_groups_and_restarts_ids():
    tracker = GroupTracker()
    tracker.update(np.vstack([trio_at(-3, 0), trio_at(3, 0)]), None, AGENT, 0.0)
    with pytest.warns(RuntimeWarning):
        tracker.update([[np.nan, 0.0]], None, AGENT, 0.1)
    tracker.reset()
    assert tracker.current == [] and tracker.previous == [] and tracker.dropped_nonfinite == 0
    (group,) = tracker.update(trio_at(2, 2), None, AGENT, 0.0)
    assert group.id == 0


def test_time_going_back_clears_memory_with_a_warning():
    tracker = GroupTracker()
    tracker.update(trio_at(0, 0), None, AGENT, 5.0)
    with pytest.warns(RuntimeWarning, match="time went back"):
        assert tracker.update(np.empty((0, 2)), None, AGENT, 1.0) == []


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((np.zeros((3, 3)), None, AGENT, 0.0), "positions"),
        ((np.zeros(3), None, AGENT, 0.0), "positions"),
        ((np.zeros((3, 2)), None, np.zeros(3), 0.0), "agent_xy"),
        ((np.zeros((3, 2)), None, [np.nan, 0.0], 0.0), "agent_xy"),
        ((np.zeros((3, 2)), None, AGENT, float("nan")), "t_s"),
    ],
)
def test_bad_update_arguments_raise(args, name):
    with pytest.raises(GroupingError, match=name):
        GroupTracker().update(*args)


def test_velocities_must_match_positions_when_used():
    tracker = GroupTracker(GroupingConfig(use_velocity=True))
    with pytest.raises(GroupingError, match="velocities"):
        tracker.update(np.zeros((3, 2)), np.zeros((2, 2)), AGENT, 0.0)


people_steps = st.lists(
    st.lists(
        st.tuples(st.integers(-40, 40), st.integers(-40, 40)).map(lambda p: (p[0] / 4, p[1] / 4)),
        max_size=30,
    ),
    min_size=1,
    max_size=6,
)


@settings(max_examples=100, deadline=None)
@given(people_steps, st.lists(st.sampled_from([0.0, 0.5, 1.0, 2.5]), min_size=6, max_size=6))
def test_tracker_invariants(steps, gaps):
    cfg = GroupingConfig()
    tracker = GroupTracker(cfg)
    t = 0.0
    for people, gap in zip(steps, gaps, strict=False):
        t += gap
        xy = np.array(people, dtype=float).reshape(-1, 2)
        groups = tracker.update(xy, None, AGENT, t)
        ids = [g.id for g in groups]
        assert len(ids) == len(set(ids))
        visible = [g for g in groups if g.visible]
        assert groups[: len(visible)] == visible, "visible groups come first"
        members = [m for g in visible for m in g.members]
        assert len(members) == len(set(members)), "a person is in one visible group"
        for g in visible:
            assert g.last_seen_s == t and len(g.core) >= 1
            assert set(g.core) | set(g.boundary) == set(g.members)
            assert (np.hypot(*xy[list(g.members)].T) <= cfg.vicinity_m).all()
        for g in groups[len(visible) :]:
            assert 0 <= t - g.last_seen_s <= cfg.forget_after_s
