"""A* optimality, flow fields, and the pseudo-LiDAR against analytic geometry."""

import math

import numpy as np
import pytest

from sango_sim.config import LidarConfig
from sango_sim.planning.astar import astar, path_length
from sango_sim.planning.flow import FlowField
from sango_sim.sensors import Lidar
from sango_sim.worlds import BOUNDARY, FREE, STATIC, GridMap


def test_astar_straight_and_diagonal_lengths() -> None:
    free = np.ones((10, 10), dtype=bool)
    assert path_length(astar(free, (0, 0), (0, 9))) == pytest.approx(9)
    assert path_length(astar(free, (0, 0), (9, 9))) == pytest.approx(9 * math.sqrt(2))
    assert path_length(astar(free, (0, 0), (3, 9))) == pytest.approx(6 + 3 * math.sqrt(2))


def test_astar_around_a_wall_and_unreachable() -> None:
    free = np.ones((7, 7), dtype=bool)
    free[1:7, 3] = False  # wall with a gap at the top row 0
    p = astar(free, (6, 0), (6, 6))
    assert p is not None and all(free[r, c] for r, c in p)
    # optimal without cutting wall corners: 2 diagonals + 4 up, 2 across the gap, mirrored down
    assert path_length(p) == pytest.approx(10 + 4 * math.sqrt(2), rel=1e-12)
    free[0, 3] = False
    assert astar(free, (6, 0), (6, 6)) is None


def test_astar_matches_dijkstra_with_noisy_costs() -> None:
    rng = np.random.default_rng(0)
    free = rng.random((25, 25)) > 0.25
    free[0, 0] = free[24, 24] = True
    cost = 1.0 + rng.random((25, 25))
    field = FlowField(free, (24, 24), cost)
    path = astar(free, (0, 0), (24, 24), cost)
    if path is None:
        assert not field.reachable[0, 0]
        return

    def cost_of(p: list[tuple[int, int]]) -> float:
        return sum(
            math.hypot(b[0] - a[0], b[1] - a[1]) * 0.5 * (cost[a] + cost[b])
            for a, b in zip(p, p[1:])
        )

    assert cost_of(path) == pytest.approx(field.dist[0, 0], rel=1e-9)
    assert cost_of(field.path((0, 0))) == pytest.approx(field.dist[0, 0], rel=1e-9)


def _hall(n: int = 40, res: float = 0.1) -> GridMap:
    cells = np.zeros((n, n), dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = BOUNDARY
    return GridMap(cells, res)


def test_lidar_wall_at_known_distance() -> None:
    cells = np.zeros((40, 40), dtype=np.int8)
    cells[:, 30] = STATIC  # wall face at x = 3.0 m
    g = GridMap(cells, 0.1)
    lid = Lidar(LidarConfig(n_beams=360, range_m=8.0), g)
    origin = np.array([1.05, 2.05])  # a cell centre: fast path
    r = lid.grid_ranges(origin)
    assert r[0] == pytest.approx(3.0 - 1.05, abs=0.05 + 1e-9)
    # oblique beam at 30 degrees: 1.95 / cos 30
    assert r[30] == pytest.approx(1.95 / math.cos(math.radians(30)), abs=0.08)
    # off-centre origin: general path
    r2 = lid.grid_ranges(np.array([1.0, 2.0]))
    assert r2[0] == pytest.approx(2.0, abs=0.05 + 1e-9)


def test_lidar_fast_and_general_paths_agree() -> None:
    rng = np.random.default_rng(1)
    cells = (rng.random((60, 60)) < 0.05).astype(np.int8)
    g = GridMap(cells, 0.1)
    lid = Lidar(LidarConfig(n_beams=90, range_m=3.0), g)
    o = np.array([3.05, 3.05])
    fast = lid.grid_ranges(o)
    slow = lid.grid_ranges(o + 1e-7)  # off-centre by a hair: general path
    assert np.mean(np.abs(fast - slow) < 0.051) > 0.97


def test_lidar_circle_analytic() -> None:
    g = _hall(200)
    lid = Lidar(LidarConfig(n_beams=4, range_m=8.0), g)
    o = np.array([5.05, 5.05])
    r = lid.scan(o, np.array([[8.05, 5.05]]), 0.3)
    assert r[0] == pytest.approx(3.0 - 0.3, abs=1e-9)
    assert r[2] == pytest.approx(5.05 - 0.1, abs=0.05 + 1e-9)  # the boundary ring behind
    far = lid.scan(o, np.array([[20.0, 5.05]]), 0.3)
    assert far[0] == pytest.approx(8.0)


def test_lidar_person_around_origin_reads_zero() -> None:
    lid = Lidar(LidarConfig(n_beams=8, range_m=8.0), _hall(100))
    r = lid.scan(np.array([5.05, 5.05]), np.array([[5.1, 5.05]]), 0.3)
    assert (r == 0).all()


def test_free_value_constant() -> None:
    assert FREE == 0


def test_windowed_people_ranges_match_brute_force() -> None:
    """The per-person beam window gives the same ranges as intersecting every beam."""
    rng = np.random.default_rng(7)
    lid = Lidar(LidarConfig(n_beams=360, range_m=8.0), _hall(200))
    for _ in range(50):
        o = rng.uniform(3, 17, 2)
        people = o + rng.uniform(-8, 8, (30, 2))
        people = people[np.hypot(*(people - o).T) > 0.35]
        got = lid.people_ranges(o, people, 0.3, np.full(360, 8.0))
        rel = people - o
        t = lid.dirs @ rel.T
        disc = 0.09 - ((rel * rel).sum(1)[None, :] - t * t)
        hit = np.where((disc >= 0) & (t > 0), t - np.sqrt(np.maximum(disc, 0)), np.inf)
        want = np.minimum(8.0, hit.min(axis=1))
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_people_ranges_take_any_point_layout() -> None:
    """The simulator's own (n, 2) float64 positions go to the kernel as they are; lists,
    float32, flat and empty inputs are converted first, and all give the same ranges."""
    rng = np.random.default_rng(3)
    lid = Lidar(LidarConfig(n_beams=90, range_m=8.0), _hall(200))
    o = np.array([10.0, 10.0])
    people = o + rng.uniform(-6, 6, (12, 2))
    base = np.full(90, 8.0)
    want = lid.people_ranges(o, people, 0.3, base)
    assert (want < 8.0).any()
    for other in (
        people.tolist(),
        people.reshape(-1),
        np.asfortranarray(people),
        people[::-1][::-1],
        np.hstack([people, people])[:, :2],  # a strided view
    ):
        got = lid.people_ranges(o, other, 0.3, base)
        np.testing.assert_array_equal(got, want)
    small = people.astype(np.float32)
    np.testing.assert_array_equal(
        lid.people_ranges(o, small, 0.3, base),
        lid.people_ranges(o, small.astype(np.float64), 0.3, base),
    )
    for empty in (np.zeros((0, 2)), [], np.zeros(0)):
        np.testing.assert_array_equal(lid.people_ranges(o, empty, 0.3, base), base)
