"""The predictive planner's compiled search (``search_compiled``) against numpy's
(``search``): the same cost, bit for bit, and the same moves, on crowds built to hit every
branch (groups that form, split, merge and vanish; one-person and collinear hulls; nobody in
view; plans ending at the goal, at the horizon and nowhere)."""

import numpy as np
import pytest
from numpy.typing import NDArray

from sango_grouping import GroupingConfig
from sango_grouping.dbscan import DENSE_MAX_N
from sango_grouping.groups import distances_to_hull
from sango_grouping.kernels import cluster_geometry
from sango_policy.lattice_search import (
    GroupZones,
    Lattice,
    _group_zone_step,
    _sources,
    _zone_distances,
    search,
    search_compiled,
)
from sango_policy.world import SangoWorld, WorldConfig
from sango_sim.scenarios import get_scenario


def _reference(
    lat: Lattice,
    start: int,
    people: NDArray[np.float64],
    step_cost: float,
    groups: bool,
    before: NDArray[np.float64],
    terminal: NDArray[np.float64] | None,
) -> tuple[float, tuple[int, ...]]:
    zones = GroupZones(GroupingConfig()) if groups else None
    if zones is not None:
        zones.step(lat.nodes, before)
    return search(
        lat, start, lambda t: people[t], people.shape[0], step_cost, zones, before=before,
        terminal=terminal,
    )  # fmt: skip


def _crowd(
    rng: np.random.Generator, centre: NDArray[np.float64], horizon: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """People around ``centre`` in clumps (some coincident, some on a line) and alone, with
    velocities that make clumps meet and part within the horizon; (now, after each step)."""
    parts = []
    for _ in range(rng.integers(0, 6)):
        c = centre + rng.uniform(-2.5, 2.5, 2)
        k = int(rng.integers(1, 9))
        kind = rng.integers(3)
        if kind == 0:  # a clump
            parts.append(c + rng.normal(0.0, 0.5, (k, 2)))
        elif kind == 1:  # coincident
            parts.append(np.repeat(c[None], k, axis=0))
        else:  # on a line
            parts.append(c + np.outer(np.arange(k) * 0.5, rng.normal(size=2)))
    parts.append(centre + rng.uniform(-4.0, 4.0, (int(rng.integers(0, 6)), 2)))
    pos = np.concatenate(parts) if parts else np.zeros((0, 2))
    # each person drifts with a clump-wide velocity or alone: clumps cross, split and merge
    vel = rng.normal(0.0, 1.0, pos.shape) * rng.choice([0.3, 1.0, 2.0], (len(pos), 1))
    ahead = (np.arange(horizon) + 1) * 0.4
    return pos, pos[None] + vel[None] * ahead[:, None, None]


@pytest.mark.parametrize("scenario", ["env-1", "env-3", "cog-complex"])
def test_compiled_search_equals_numpy_search(scenario: str) -> None:
    world = SangoWorld(get_scenario(scenario).config, WorldConfig(), seed=0)
    rng = np.random.default_rng(1)
    outcomes = {"goal": 0, "horizon": 0, "none": 0}
    for seed in range(4):
        world.reset(seed)
        full = Lattice.of(world.sim)
        free = np.nonzero(np.isfinite(full.geodesic_m))[0]
        goal = np.nonzero(full.at_goal)[0]
        for trial in range(40):
            near_goal = trial % 4 == 0 and len(goal)
            k = int(rng.choice(goal if near_goal else free))
            horizon = int(rng.integers(1, 10))
            lat, start = full.window(k, horizon)
            pos, people = _crowd(rng, lat.nodes[start], horizon)
            step_cost = float(rng.choice([0.05, 0.25, 1.0]))
            geo = lat.geodesic_m
            terminal = None if trial % 3 == 0 else np.where(np.isfinite(geo), geo, np.inf)
            for groups in (False, True):
                want = _reference(lat, start, people, step_cost, groups, pos, terminal)
                got = search_compiled(
                    lat, start, people, step_cost, GroupingConfig() if groups else None, pos,
                    terminal,
                )  # fmt: skip
                assert got is not None
                assert np.float64(got[0]).tobytes() == np.float64(want[0]).tobytes(), (
                    seed, trial, groups, got[0], want[0],
                )  # fmt: skip
                assert got[1] == want[1], (seed, trial, groups)
                if not want[1]:
                    outcomes["none"] += 1
                elif len(want[1]) < horizon:
                    outcomes["goal"] += 1
                else:
                    outcomes["horizon"] += 1
    assert all(outcomes.values()), outcomes  # every way a search ends was compared


def test_compiled_search_declines_a_crowd_too_large_for_dense_dbscan() -> None:
    world = SangoWorld(get_scenario("env-1").config, WorldConfig(), seed=0)
    world.reset(0)
    lat, start = Lattice.of(world.sim).window(0, 2)
    people = np.zeros((2, DENSE_MAX_N + 1, 2))
    assert search_compiled(lat, start, people, 0.25, GroupingConfig(), people[0], None) is None
    assert search_compiled(lat, start, people, 0.25, None, people[0], None) is not None
    few = people[:, :DENSE_MAX_N]
    assert search_compiled(lat, start, few, 0.25, GroupingConfig(), few[0], None) is not None


def test_compiled_group_zones_equal_group_zones_step_by_step() -> None:
    """Every step's group-zone depth (bits), inside and matched zone before, as
    :class:`GroupZones` gives them, along crowds whose clumps cross, split and merge."""
    world = SangoWorld(get_scenario("env-1").config, WorldConfig(), seed=0)
    world.reset(0)
    full = Lattice.of(world.sim)
    rng = np.random.default_rng(2)
    cfg = GroupingConfig()
    matched_by_one = 0
    for trial in range(60):
        lat, start = full.window(int(rng.integers(full.nodes.shape[0])), 8)
        pos, people = _crowd(rng, lat.nodes[start], 12)
        zones = GroupZones(cfg)
        zones.step(lat.nodes, pos)
        n = lat.nodes.shape[0]
        none = np.full(len(pos), -1)
        labels, inside, _ = _group_zone_step(
            lat.nodes, pos, cfg.eps_m, cfg.min_samples, none, np.zeros((0, n), bool), np.zeros(n)
        )
        for t in range(people.shape[0]):
            prev_members = zones.prev_members
            want_depth, want_in, want_before = zones.step(lat.nodes, people[t])
            depth = np.zeros(n)
            labels_t, got_in, got_before = _group_zone_step(
                lat.nodes, people[t], cfg.eps_m, cfg.min_samples, labels, inside, depth
            )
            assert depth.tobytes() == (0.0 + want_depth).tobytes(), (trial, t)
            assert np.array_equal(got_in, want_in) and np.array_equal(got_before, want_before)
            for members in (set(np.nonzero(labels_t == j)[0]) for j in range(got_in.shape[0])):
                shared = sorted(len(members & m) for m in prev_members)
                matched_by_one += bool(shared) and shared[-1] == 1
            labels, inside = labels_t, got_in
    assert matched_by_one  # a zone continued through one shared member was compared


def test_compiled_zone_distances_equal_distances_to_hull() -> None:
    """Bit for bit, on hulls of 1 to 7 points (coincident and collinear ones too), and within
    the cap when one is given (inf only beyond it)."""
    rng = np.random.default_rng(3)
    for trial in range(2000):
        k = int(rng.integers(1, 8))
        pts = rng.normal(0.0, 1.0, (k, 2))
        if trial % 5 == 0:
            pts[:] = pts[0]
        elif trial % 5 == 1:
            pts = pts[0] + np.outer(np.arange(k), rng.normal(size=2))
        _, _, _, _, hull, _ = cluster_geometry(pts, np.zeros(k, np.int64), np.arange(k))
        nodes = rng.uniform(-4.0, 4.0, (60, 2))
        want = distances_to_hull(nodes, hull)
        got = np.empty(60)
        _zone_distances(nodes, hull, np.inf, got)
        assert got.tobytes() == want.tobytes(), trial
        _zone_distances(nodes, hull, 1.5, got)
        near = want <= 1.5
        assert got[near].tobytes() == want[near].tobytes() and (got[~near] >= 1.5).all()


def _window_in_numpy(lat: Lattice, start: int, radius: int) -> tuple[NDArray, NDArray]:
    """The window's node indices and neighbours as numpy gathers them (the kernel's
    reference)."""
    w, h = lat.shape
    si, sj = divmod(start, h)
    rows = np.arange(max(si - radius, 0), min(si + radius, w - 1) + 1)
    cols = np.arange(max(sj - radius, 0), min(sj + radius, h - 1) + 1)
    idx = (rows[:, None] * h + cols[None, :]).ravel()
    local = np.full(lat.nodes.shape[0], -1, dtype=np.int64)
    local[idx] = np.arange(idx.size)
    sub = lat.nb[:, idx]
    return idx, np.where(sub >= 0, local[sub], -1)


@pytest.mark.parametrize("scenario", ["env-2", "cog-complex"])
def test_windows_nearest_nodes_and_geodesics_equal_numpys(scenario: str) -> None:
    world = SangoWorld(get_scenario(scenario).config, WorldConfig(), seed=0)
    world.reset(1)
    full = Lattice.of(world.sim)
    sim = world.sim
    geo = np.array([sim.geodesic_to_goal(p) for p in full.nodes])
    assert full.geodesic_m.tobytes() == geo.tobytes()
    rng = np.random.default_rng(4)
    corners = [0, full.shape[1] - 1, full.nodes.shape[0] - 1]
    for k in [*corners, *rng.integers(full.nodes.shape[0], size=30).tolist()]:
        for radius in (1, 3, 8):
            lat, start = full.window(int(k), radius)
            idx, nb = _window_in_numpy(full, int(k), radius)
            assert np.array_equal(lat.nodes, full.nodes[idx]) and np.array_equal(lat.nb, nb)
            assert np.array_equal(lat.source, _sources(nb))
            assert start == int(np.nonzero(idx == k)[0][0])
    step = sim.config.agent.step_cells * sim.grid.resolution_m
    xs = np.concatenate(
        [
            rng.uniform(0.0, sim.grid.width_m, (200, 2)),
            full.nodes[rng.integers(full.nodes.shape[0], size=50)],  # on a node
            full.nodes[:50] + np.array([0.5 * step, 0.0]),  # halfway between two: a tie
        ]
    )
    for xy in xs:
        assert full.node_of(xy) == int(np.argmin(np.hypot(*(full.nodes - xy).T)))
