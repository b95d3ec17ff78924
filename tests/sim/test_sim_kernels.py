"""The compiled kernels against plain reference computations (scipy, brute force)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from sango_sim import kernels
from sango_sim.planning.flow import _OFFS, _STEP, FlowField
from sango_sim.worlds.grid import WALL, GridMap


def _random_grid(rng: np.random.Generator, rows: int = 30, cols: int = 40) -> GridMap:
    cells = np.zeros((rows, cols), dtype=np.int8)
    cells[rng.random((rows, cols)) < 0.15] = WALL
    return GridMap(cells, 0.25)


def test_obstacle_distance_matches_brute_force_over_every_square() -> None:
    rng = np.random.default_rng(3)
    g = _random_grid(rng)
    pts = rng.uniform(0, [g.width_m, g.height_m], (400, 2))
    d, u = g.obstacle_distance(pts)
    r, c = np.nonzero(g.occupied)
    lo = np.stack([c * 0.25, r * 0.25], 1)
    q = np.clip(pts[:, None, :], lo, lo + 0.25)
    brute = np.hypot(*(pts[:, None, :] - q).transpose(2, 0, 1)).min(axis=1)
    # The 9-candidate lookup is exact whenever the nearest square lies within one cell of the
    # point's own nearest cell, which holds for points this close to obstacles.
    close = brute < 0.5
    assert close.sum() > 200
    np.testing.assert_allclose(d[close], brute[close], atol=1e-12)
    assert np.all(d >= brute - 1e-12)
    inside = d == 0
    np.testing.assert_allclose(np.hypot(u[~inside, 0], u[~inside, 1]), 1.0)
    assert np.all(u[inside] == 0)


def _sfm_dense(pos, vel, v_des, speed, is_sfm, wd, wu, r, tau, a, b, aw, bw, h, robot):
    cutoff = 2 * r + 4 * b + 0.5
    diff = pos[:, None, :] - pos[None, :, :]
    d = np.hypot(diff[..., 0], diff[..., 1])
    np.fill_diagonal(d, np.inf)
    near = d < cutoff
    dd = np.maximum(d, 1e-6)
    f = np.where(near, a * np.exp((2 * r - dd) / b) / dd, 0.0)[..., None] * diff
    acc = f.sum(axis=1) + (aw * np.exp((r - wd) / bw))[:, None] * wu
    if robot[2] >= 0:  # the robot repels like a person of its radius
        rd = pos - np.array(robot[:2])
        dr = np.maximum(np.hypot(rd[:, 0], rd[:, 1]), 1e-6)
        mag = np.where(dr < r + robot[2] + 4 * b + 0.5, a * np.exp((r + robot[2] - dr) / b), 0)
        acc += (mag / dr)[:, None] * rd
    g = h / tau
    v = (vel + acc * h + v_des * g) / (1 + g)
    sp = np.hypot(v[:, 0], v[:, 1])
    v *= np.minimum(1.0, 1.3 * speed / np.maximum(sp, 1e-9))[:, None]
    return np.where(is_sfm[:, None], v, v_des)


@pytest.mark.parametrize("n, robot", [(2, False), (30, False), (400, False), (30, True)])
def test_sfm_cell_list_matches_dense_pairs(n: int, robot: bool) -> None:
    rng = np.random.default_rng(n)
    side = math.sqrt(n) * 1.2
    pos = rng.uniform(0, side, (n, 2))
    vel = rng.normal(0, 0.5, (n, 2))
    v_des = rng.normal(0, 1.0, (n, 2))
    speed = rng.uniform(0.5, 1.4, n)
    is_sfm = rng.random(n) < 0.7
    wd = rng.uniform(0.3, 3.0, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    wu = np.stack([np.cos(ang), np.sin(ang)], 1)
    args = (0.3, 0.5, 2.0, 0.3, 3.0, 0.2, 0.25)
    out = v_des.copy()
    rob = (side / 2, side / 2, 0.3) if robot else (0.0, 0.0, -1.0)
    kernels.sfm_velocities(pos, vel, v_des, speed, is_sfm, wd, wu, *args, out, *rob)
    ref = _sfm_dense(pos, vel, v_des, speed, is_sfm, wd, wu, *args, rob)
    np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-12)


def test_flow_field_distances_match_scipy_dijkstra() -> None:
    rng = np.random.default_rng(5)
    free = rng.random((25, 31)) > 0.2
    free[12, 15] = True
    cost = 1.0 + rng.random(free.shape)
    rows, cols = free.shape
    src, dst, w = [], [], []
    for u in range(rows * cols):
        r, c = divmod(u, cols)
        if not free[r, c]:
            continue
        for (dr, dc), step in zip(_OFFS, _STEP):
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols and free[nr, nc]):
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            src.append(u)
            dst.append(nr * cols + nc)
            w.append(step * 0.5 * (cost[r, c] + cost[nr, nc]))
    graph = coo_matrix((w, (src, dst)), shape=(rows * cols,) * 2).tocsr()
    ref = dijkstra(graph, directed=True, indices=12 * cols + 15).reshape(rows, cols)
    field = FlowField(free, (12, 15), cost)
    np.testing.assert_allclose(field.dist, ref, rtol=1e-12)
    # every reachable cell's next cell realises its distance
    for r, c in zip(*np.nonzero(field.reachable)):
        if (r, c) == (12, 15):
            continue
        nr, nc = divmod(int(field.next_flat[r * cols + c]), cols)
        step = math.sqrt(2) if (nr != r and nc != c) else 1.0
        hop = step * 0.5 * (cost[r, c] + cost[nr, nc])
        assert field.dist[r, c] == pytest.approx(field.dist[nr, nc] + hop, rel=1e-12)


def test_lidar_skipping_matches_testing_every_sample() -> None:
    from sango_sim.config import LidarConfig
    from sango_sim.sensors import Lidar

    rng = np.random.default_rng(11)
    cells = np.zeros((60, 80), dtype=np.int8)
    cells[rng.random(cells.shape) < 0.02] = WALL  # scattered specks, no boundary ring
    g = GridMap(cells, 0.1)
    lidar = Lidar(LidarConfig(n_beams=360, range_m=8.0), g)
    for origin in rng.uniform([0.5, 0.5], [7.5, 5.5], (20, 2)):
        pts = origin + lidar.dirs[:, None, :] * lidar.radii[None, :, None]
        c = np.floor(pts[..., 0] / 0.1).astype(int)
        r = np.floor(pts[..., 1] / 0.1).astype(int)
        out = (c < 0) | (r < 0) | (c >= 80) | (r >= 60)
        hit = out | g.occupied[np.clip(r, 0, 59), np.clip(c, 0, 79)]
        step = lidar.radii[1] - lidar.radii[0]
        ref = np.where(hit.any(1), lidar.radii[hit.argmax(1)] - step / 2, 8.0)
        np.testing.assert_array_equal(lidar.grid_ranges(origin), np.minimum(ref, 8.0))


def test_edge_cases_of_the_kernels() -> None:
    """Non-finite moves are refused, an obstacle-free grid has no phantom obstacle, a blocked
    destination is reachable from nowhere."""
    empty = GridMap(np.zeros((20, 20), dtype=np.int8), 0.1)
    d, u = empty.obstacle_distance(np.array([[0.05, 0.05]]))
    assert np.isinf(d[0]) and np.all(u == 0)
    wd, wu = np.full(2, np.inf), np.zeros((2, 2))
    pos = np.array([[0.15, 0.15], [1.0, 1.0]])
    vel = np.array([[1.0, 1.0], [np.nan, 0.0]])
    new, v = kernels.move_people(pos, vel, 0.1, 0.25, empty.nearest_squares, 0.1, 20, 20, wd, wu)
    np.testing.assert_allclose(new[0], [0.25, 0.25])  # moves freely (no obstacle at origin)
    np.testing.assert_array_equal(new[1], pos[1])  # NaN velocity: stays put
    assert np.all(np.isfinite(v[1]))
    free = np.ones((3, 3), dtype=bool)
    free[1, 1] = False
    field = FlowField(free, (1, 1), None)
    assert field.reachable.sum() == 1  # only the destination itself


def test_arrived_matches_the_numpy_test() -> None:
    """The arrival kernel picks exactly the moving people strictly within reach, in order."""
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 4, (60, 2))
    dest = rng.uniform(0, 4, (8, 2))
    dest_k = rng.integers(0, 8, 60)
    moving = np.sort(rng.choice(60, 45, replace=False))
    pos[moving[0]] = dest[dest_k[moving[0]]] + [0.6, 0.0]  # exactly at the radius: not arrived
    rel = pos[moving] - dest[dest_k[moving]]
    ref = moving[np.einsum("ij,ij->i", rel, rel) < 0.6 * 0.6]
    got = kernels.arrived(pos, dest, dest_k, moving, 0.6)
    assert len(ref) > 3
    np.testing.assert_array_equal(got, ref)


def test_scalar_and_fused_queries_match_the_array_versions() -> None:
    """The robot's per-step scalar queries give what the array versions give, also outside
    the grid and on cell edges; the fused gap kernel matches the numpy distances."""
    rng = np.random.default_rng(4)
    cells = (rng.random((30, 40)) < 0.2).astype(np.int8)
    g = GridMap(cells, 0.1)
    pts = np.vstack([rng.uniform(-0.5, 4.5, (400, 2)), rng.integers(0, 41, (100, 2)) / 10])
    for x, y in pts.tolist():
        assert g.kind_at_point(x, y) == int(g.kind_at(np.array([x, y]))[0])
        assert g.boundary_distance_at(x, y) == float(g.boundary_distance(np.array([x, y]))[0])
    pos = rng.uniform(0, 10, (50, 2))
    gap, hit, seen = kernels.people_gaps(pos, 5.0, 5.0, 2.0, 4.0)
    centre = np.hypot(pos[:, 0] - 5.0, pos[:, 1] - 5.0)
    np.testing.assert_array_equal(gap, centre - 2.0)
    np.testing.assert_array_equal(hit, np.nonzero(centre - 2.0 <= 0)[0])
    np.testing.assert_array_equal(seen, np.nonzero(centre <= 4.0)[0])
    assert len(hit) and len(seen) > len(hit)
