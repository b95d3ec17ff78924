"""GroupTracker's compiled step against its numpy route: bit-identical groups, memory, counters
and warnings, also where the compiled step hands over to numpy (extreme coordinates)."""

import struct
import warnings

import numpy as np
import pytest

import sango_grouping.tracker as tracker_module
from sango_grouping.config import GroupingConfig
from sango_grouping.dbscan import NEAR_FALLBACK, NEAR_OK
from sango_grouping.groups import Group, convex_hull, groups_from_labels
from sango_grouping.tracker import GroupTracker


def numpy_route(cfg: GroupingConfig) -> GroupTracker:
    """A tracker that always takes the numpy route, as for a config numba can not take."""
    tracker = GroupTracker(cfg)
    tracker._compiled_for, tracker._compiled = cfg, None
    return tracker


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def snapshot(groups: list[Group]) -> list[tuple]:
    return [
        (
            g.id,
            g.members,
            g.core,
            g.boundary,
            tuple(map(bits, g.centroid)),
            bits(g.radius_m),
            g.hull.dtype.str,
            g.hull.shape,
            g.hull.tobytes(),
            g.hull.flags.writeable,
            bits(g.last_seen_s),
            g.visible,
            sorted(vars(g)),
        )
        for g in groups
    ]


def state(tracker: GroupTracker) -> tuple:
    return (
        snapshot(tracker.current),
        snapshot(tracker.previous),
        list(tracker._memory),
        snapshot(list(tracker._memory.values())),
        tracker._next_id,
        tracker.dropped_nonfinite,
    )


def step(tracker: GroupTracker, *args) -> tuple:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        groups = tracker.update(*args)
    said = [(str(w.message), w.category, w.filename, w.lineno) for w in caught]
    return snapshot(groups), said, state(tracker)


def random_steps(rng: np.random.Generator, n_steps: int):
    """People in a few groups drifting around the agent; now and then a new crowd of 0-3
    people, coincident or collinear people, NaN rows, time going back, no velocities."""
    n = int(rng.choice([0, 1, 2, 3, 8, 20, 40]))
    centres = rng.uniform(-6, 6, (max(1, n // 4), 2))
    pos = centres[rng.integers(len(centres), size=n)] + rng.normal(0, 0.7, (n, 2))
    vel = rng.normal(0, 1, (n, 2))
    t = 0.0
    for _ in range(n_steps):
        pos = pos + rng.normal(0, 0.15, pos.shape)
        p, v = pos.copy(), vel.copy()
        kind = rng.random()
        if kind < 0.1:
            p = rng.uniform(-2, 2, (int(rng.integers(0, 4)), 2))
            v = np.zeros_like(p)
        elif kind < 0.2 and len(p):
            p[:] = p[0]  # everyone at one spot
        elif kind < 0.3 and len(p):
            p[:, 1] = np.round(p[:, 0])  # collinear, on a lattice
        if rng.random() < 0.15 and len(p):
            p[rng.integers(len(p)), rng.integers(2)] = rng.choice([np.nan, np.inf])
        if rng.random() < 0.1 and len(v):
            v[rng.integers(len(v))] = np.nan
        t += float(rng.choice([0.1, 0.1, 0.5, 3.0, -1.0]))
        yield p, (None if rng.random() < 0.1 else v), rng.normal(0, 1.5, 2), t


CONFIGS = [
    GroupingConfig(),
    GroupingConfig(use_velocity=True),
    GroupingConfig(use_velocity=True, velocity_weight_s=0.5, min_samples=2),
    GroupingConfig(min_samples=1, eps_m=1.0, match_distance_m=0.0, forget_after_s=0.0),
    GroupingConfig(min_samples=2, vicinity_m=4.0, match_distance_m=4.0),
]


@pytest.fixture
def compiled_calls(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The status of every compiled step taken."""
    calls: list[int] = []
    real = tracker_module.near_dbscan

    def counted(*args):
        out = real(*args)
        calls.append(int(out[0]))
        return out

    monkeypatch.setattr(tracker_module, "near_dbscan", counted)
    return calls


@pytest.mark.parametrize("cfg", CONFIGS)
def test_compiled_step_matches_the_numpy_route_bit_for_bit(cfg, compiled_calls):
    rng = np.random.default_rng(7)
    fast, slow = GroupTracker(cfg), numpy_route(cfg)
    n_groups = 0
    for episode in range(12):
        fast.reset()
        slow.reset()
        for args in random_steps(rng, 25):
            got = step(fast, *args)
            n_calls = len(compiled_calls)
            assert got == step(slow, *args), episode
            assert len(compiled_calls) == n_calls  # the numpy route never compiled
            n_groups += len(got[0])
    assert NEAR_OK in compiled_calls and n_groups > 100


@pytest.mark.parametrize(
    ("scale", "shift"), [(1e-310, 0.0), (1e-125, 0.0), (1e300, 0.0), (1e118, 1e130), (1.0, 1e125)]
)
def test_extreme_coordinates_give_numpy_results_and_warnings(
    scale, shift, compiled_calls, monkeypatch
):
    """Tiny or huge offsets from the agent go the numpy route; a scene moving so far between
    steps that numpy could overflow on the centroid distances has those computed in numpy."""
    numpy_distances = []
    real = tracker_module._centroid_distances

    def counted(*args):
        numpy_distances.append(1)
        return real(*args)

    monkeypatch.setattr(tracker_module, "_centroid_distances", counted)
    cfg = GroupingConfig(vicinity_m=1e308, eps_m=1.5 * scale, match_distance_m=1e308)
    rng = np.random.default_rng(3)
    fast, slow = GroupTracker(cfg), numpy_route(cfg)
    fast_distances = 0
    for k in range(6):
        with np.errstate(all="ignore"):
            pos = rng.normal(0, 1, (9, 2)) * scale + [[k * shift, 0.0]]
        agent = np.array([k * shift, 0.0])
        with np.errstate(all="warn"):
            before = len(numpy_distances)
            got = step(fast, pos, None, agent, 0.1 * k)
            fast_distances += len(numpy_distances) - before
            assert got == step(slow, pos, None, agent, 0.1 * k)
            assert got[0]
    if shift:
        assert set(compiled_calls) == {NEAR_OK} and fast_distances > 0
    else:
        assert set(compiled_calls) == {NEAR_FALLBACK}


def test_hulls_with_more_chain_vertices_than_members_stay_in_bounds():
    """Rounding in the cross products of nearly collinear (or huge) points can make the hull
    chains keep more vertices than a cluster has members. The hulls are then still the
    reference's, whole, and nothing is written past the end of the hull array (the kernel's
    array used to have one row per clustered point: it cut such hulls short and corrupted the
    heap)."""
    rng = np.random.default_rng(0)
    longer = 0
    for trial in range(600):
        n = int(rng.integers(3, 12))
        x = rng.uniform(-2, 2, n)
        xy = np.c_[x, rng.uniform(-1, 1) * x + rng.uniform(-1, 1)]
        if trial % 3 == 0:
            xy = rng.normal(0, 1, (n, 2)) * 1e300
        labels = rng.integers(-1, 2, n)
        with np.errstate(all="ignore"):
            groups = groups_from_labels(xy, labels, np.ones(n, bool), np.arange(n), 0.0)
            want = [convex_hull(xy[list(g.members)]) for g in groups]
        longer += any(w.shape[0] > len(g.members) for w, g in zip(want, groups, strict=True))
        for w, g in zip(want, groups, strict=True):
            assert g.hull.tobytes() == w.tobytes()
    assert longer > 10


def reference_ids(members, dist, known, limit, next_id):
    """Id matching as specified: the most shared members first, then the nearest centroid
    within `limit`, ties by known id; each known id at most once; else new ids in order."""
    known_ids = [g.id for g in known]
    candidates = sorted(
        (-len(set(cm) & set(g.members)), dist[i][k], g.id, i, k)
        for i, cm in enumerate(members)
        for k, g in enumerate(known)
        if set(cm) & set(g.members)
    ) + sorted(
        (dist[i][k], g.id, i, k)
        for i in range(len(members))
        for k, g in enumerate(known)
        if dist[i][k] <= limit
    )
    ids: list[int | None] = [None] * len(members)
    for *_, i, k in candidates:
        if ids[i] is None and known_ids[k] not in ids:
            ids[i] = known_ids[k]
    out = []
    for gid in ids:
        if gid is None:
            gid, next_id = next_id, next_id + 1
        out.append(gid)
    return out


def test_id_matching_follows_overlap_then_distance():
    rng = np.random.default_rng(11)
    hull = np.zeros((1, 2))
    hull.setflags(write=False)
    for _ in range(3000):
        n_c, n_k = int(rng.integers(0, 5)), int(rng.integers(0, 5))
        members = [
            tuple(sorted(set(rng.integers(0, 12, rng.integers(1, 5)).tolist())))
            for _ in range(n_c)
        ]
        known = [
            Group(
                int(gid),
                tuple(sorted(set(rng.integers(0, 12, rng.integers(1, 5)).tolist()))),
                (),
                (),
                (0.0, 0.0),
                0.0,
                hull,
                0.0,
                True,
            )
            for gid in rng.choice(20, n_k, replace=False)
        ]
        dist = np.round(rng.uniform(0, 3, (n_c, n_k)), 1).tolist()  # ties
        tracker = GroupTracker(GroupingConfig(match_distance_m=1.5))
        tracker._next_id = 20
        want = reference_ids(members, dist, known, 1.5, 20)
        assert tracker._matched_ids(members, dist, known) == want
        assert tracker._next_id == 20 + sum(gid >= 20 for gid in want)
