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
    _numpy_dot_fma,
    _sources,
    _zone_distances,
    search,
    search_compiled,
)
from sango_policy.world import SangoWorld, WorldConfig
from sango_sim.scenarios import get_scenario

FMA = _numpy_dot_fma()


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
            lat.nodes, pos, cfg.eps_m, cfg.min_samples, none, np.zeros((0, n), bool), np.zeros(n),
            FMA,
        )  # fmt: skip
        for t in range(people.shape[0]):
            prev_members = zones.prev_members
            want_depth, want_in, want_before = zones.step(lat.nodes, people[t])
            depth = np.zeros(n)
            labels_t, got_in, got_before = _group_zone_step(
                lat.nodes, people[t], cfg.eps_m, cfg.min_samples, labels, inside, depth, FMA
            )
            assert depth.tobytes() == (0.0 + want_depth).tobytes(), (trial, t)
            assert np.array_equal(got_in, want_in) and np.array_equal(got_before, want_before)
            for members in (set(np.nonzero(labels_t == j)[0]) for j in range(got_in.shape[0])):
                shared = sorted(len(members & m) for m in prev_members)
                matched_by_one += bool(shared) and shared[-1] == 1
            labels, inside = labels_t, got_in
    assert matched_by_one  # a zone continued through one shared member was compared


def test_compiled_zone_distances_equal_distances_to_hull() -> None:
    """Bit for bit, on hulls of 1 to 7 points (coincident, collinear and axis-aligned ones
    too), and within the cap when one is given (beyond it only inf, or 0 where
    distances_to_hull puts a far node inside: on the line of an axis-aligned row)."""
    rng = np.random.default_rng(3)
    inside_far = 0
    for trial in range(2000):
        k = int(rng.integers(1, 8))
        pts = rng.normal(0.0, 1.0, (k, 2))
        if trial % 5 == 0:
            pts[:] = pts[0]
        elif trial % 5 == 1:
            pts = pts[0] + np.outer(np.arange(k), rng.normal(size=2))
        elif trial % 5 == 2:  # a row along x or y: cross products exactly 0 on its line
            pts[:, trial % 2] = pts[0, trial % 2]
        _, _, _, _, hull, _ = cluster_geometry(pts, np.zeros(k, np.int64), np.arange(k))
        nodes = rng.uniform(-4.0, 4.0, (60, 2))
        nodes[:10, trial % 2] = pts[0, trial % 2]  # some nodes on that line
        want = distances_to_hull(nodes, hull)
        got = np.empty(60)
        _zone_distances(nodes, hull, np.inf, FMA, got)
        assert got.tobytes() == want.tobytes(), trial
        _zone_distances(nodes, hull, 1.5, FMA, got)
        capped = got != want
        assert (got[capped] == np.inf).all() and (want[capped] > 1.5).all(), trial
        lo, hi = hull.min(axis=0) - 1.5, hull.max(axis=0) + 1.5
        beyond = ((nodes < lo) | (nodes > hi)).any(axis=1)
        inside_far += int((beyond & (want == 0.0)).sum())
    assert inside_far  # nodes beyond the cap that distances_to_hull puts inside were compared


def test_numpy_dot_rounding_is_known_here() -> None:
    """Where this fails, numpy's BLAS rounds a 2-vector dot neither as FMA nor as two
    roundings, and the predictive planner searches with numpy (slower, the same plans)."""
    assert FMA is not None


def test_a_one_node_lattice_and_a_large_crowd_go_to_numpys_search() -> None:
    world = SangoWorld(get_scenario("env-1").config, WorldConfig(), seed=0)
    world.reset(0)
    full = Lattice.of(world.sim)
    one = Lattice(full.nodes[:1], full.nb[:, :1] * 0, full.source[:, :1] * 0, full.at_goal[:1],
                  full.geodesic_m[:1], (1, 1))  # fmt: skip
    people = np.zeros((2, 9, 2))
    assert search_compiled(one, 0, people, 0.25, None, people[0], None) is None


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


def test_the_agent_plans_the_same_through_numpys_search(monkeypatch) -> None:
    """The predictive agent's fallback (a crowd too large for the compiled DBSCAN) takes the
    same moves as its compiled search, along its own episodes with groups."""
    import sango_policy.lattice_search as ls
    from sango_policy.agents.predictive import PredictiveAgent

    def moves(world: SangoWorld) -> list[int]:
        agent = PredictiveAgent(step_cost=0.25, groups=True)
        out = []
        for seed in range(2):
            world.reset(seed)
            agent.reset(world.sim)
            for _ in range(25):
                a = agent.act(world)
                out.append(a)
                info, _ = world.step(a)
                if info.reached_goal or info.timeout:
                    break
        return out

    world = SangoWorld(get_scenario("env-2").config, WorldConfig(), seed=0)
    compiled = moves(world)
    calls = []
    monkeypatch.setattr(ls, "DENSE_MAX_N", -1)  # every crowd too large: numpy's search
    monkeypatch.setattr(ls, "search", lambda *a, **k: calls.append(1) or search(*a, **k))
    import sango_policy.agents.predictive as pred

    monkeypatch.setattr(pred, "search", ls.search)
    assert moves(world) == compiled and len(calls) == len(compiled)


def test_a_flat_group_on_the_robots_row_is_priced_as_numpy_prices_it() -> None:
    """Three people in a row along x (or y), level with the robot, 3 m away: their hull is
    flat, and distances_to_hull puts every node on its line inside the zone, however far;
    the compiled search must price those nodes so too."""
    world = SangoWorld(get_scenario("env-1").config, WorldConfig(), seed=0)
    world.reset(0)
    full = Lattice.of(world.sim)
    free = np.nonzero(np.isfinite(full.geodesic_m))[0]
    rng = np.random.default_rng(5)
    inside_far = 0
    for k in rng.choice(free, 120):
        lat, start = full.window(int(k), 3)
        x0, y0 = lat.nodes[start]
        off = np.sort(rng.uniform(-0.8, 0.8, 3)) + rng.choice([-3.0, 3.0])
        along_x = bool(rng.integers(2))
        pos = np.stack([x0 + off, np.full(3, y0)] if along_x else [np.full(3, x0), y0 + off], 1)
        people = np.repeat(pos[None], 3, axis=0)
        terminal = np.where(np.isfinite(lat.geodesic_m), lat.geodesic_m, np.inf)
        want = _reference(lat, start, people, 0.25, True, pos, terminal)
        got = search_compiled(lat, start, people, 0.25, GroupingConfig(), pos, terminal)
        assert got is not None and got[0] == want[0] and got[1] == want[1], int(k)
        cfg, n = GroupingConfig(), lat.nodes.shape[0]
        want_depth, want_in, _ = GroupZones(cfg).step(lat.nodes, pos)
        depth = np.zeros(n)
        _, got_in, _ = _group_zone_step(
            lat.nodes, pos, cfg.eps_m, cfg.min_samples, np.full(3, -1), np.zeros((0, n), bool),
            depth, FMA,
        )  # fmt: skip
        assert depth.tobytes() == (0.0 + want_depth).tobytes() and np.array_equal(got_in, want_in)
        far = np.abs(lat.nodes[:, 0 if along_x else 1] - (x0 if along_x else y0) - off[1]) > 2.5
        inside_far += int((want_in[0] & far).sum())
    assert inside_far  # nodes far along the row that distances_to_hull puts inside
