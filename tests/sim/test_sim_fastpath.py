"""The simulator's fast paths give what the plain computations give, bit for bit: the LiDAR's
skip table, the flow field's bucket queue, the robot's cached goal distances, the crowd's
compiled placement and the compiled grid helpers (ORCA: tests/sim/test_sim_orca.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from crowd_reference import crowd_state, reference_step
from scipy import ndimage

from sango_sim import kernels
from sango_sim.config import LidarConfig
from sango_sim.errors import PlacementError
from sango_sim.params import override
from sango_sim.pedestrians import crowd as crowd_module
from sango_sim.pedestrians.crowd import Crowd
from sango_sim.planning.flow import _OFFS, _STEP, FlowField
from sango_sim.scenarios import get_scenario
from sango_sim.sensors import Lidar
from sango_sim.simulator import Simulator
from sango_sim.worlds.grid import BOUNDARY, FREE, STATIC, WALL, GridMap


def _every_sample(lidar: Lidar, grid: GridMap, origin: np.ndarray) -> np.ndarray:
    rows, cols = grid.cells.shape
    pts = origin + lidar.dirs[:, None, :] * lidar.radii[None, :, None]
    c = np.floor(pts[..., 0] / grid.resolution_m).astype(int)
    r = np.floor(pts[..., 1] / grid.resolution_m).astype(int)
    out = (c < 0) | (r < 0) | (c >= cols) | (r >= rows)
    hit = out | grid.occupied[np.clip(r, 0, rows - 1), np.clip(c, 0, cols - 1)]
    step = lidar.radii[1] - lidar.radii[0]
    ref = np.where(hit.any(1), lidar.radii[hit.argmax(1)] - step / 2, lidar.cfg.range_m)
    return np.minimum(ref, lidar.cfg.range_m)


@pytest.mark.parametrize("seed", range(4))
def test_lidar_skip_table_matches_testing_every_sample(seed: int) -> None:
    """Walls along the axes (rays graze them), specks, a boundary ring; origins anywhere,
    on cell edges and corners included."""
    rng = np.random.default_rng(seed)
    res = (0.1, 0.25, 1.0, 0.3)[seed]
    rows, cols = 50, 70
    cells = np.zeros((rows, cols), dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = BOUNDARY
    cells[rng.random(cells.shape) < 0.01] = STATIC
    for _ in range(6):
        r, c = int(rng.integers(rows)), int(rng.integers(cols))
        cells[r, c : c + int(rng.integers(3, 30))] = WALL
        cells[r : r + int(rng.integers(3, 30)), c] = WALL
    g = GridMap(cells, res)
    lidar = Lidar(LidarConfig(n_beams=360, range_m=float(rng.uniform(2, 12))), g)
    origins = np.concatenate(
        [
            rng.uniform(-0.5, [cols * res + 0.5, rows * res + 0.5], (30, 2)),
            rng.integers(0, [cols, rows], (15, 2)) * res,  # cell corners
            (rng.integers(0, [cols, rows], (15, 2)) + 0.5) * res,  # cell centres
        ]
    )
    for o in origins:
        np.testing.assert_array_equal(lidar.grid_ranges(o), _every_sample(lidar, g, o))


def test_lidar_skip_table_is_at_least_one_and_zero_free_nowhere() -> None:
    g = GridMap(np.zeros((5, 7), dtype=np.int8), 0.1)
    lidar = Lidar(LidarConfig(n_beams=8, range_m=1.0), g)
    assert lidar._clear.dtype == np.int16 and (lidar._clear >= 1).all()
    # Cell (2, 3) of an empty 5 x 7 grid is 0.2 m, square to square, from the ring of
    # occupied cells around it: samples up to 3 steps (0.15 m) ahead are free, the 4th is
    # the next to test. A cell beside the ring may be next to an obstacle: 1.
    assert lidar._clear[2, 3] == 4 and lidar._clear[0, 3] == 1


def _settle_both(
    free: np.ndarray, cost: np.ndarray, dest: int
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """flow_field's settling through the heap and through the buckets on the same input."""
    rows, cols = free.shape
    rcols = cols + 2
    ring, pcost, lo, hi = kernels.pad_grid(free, cost)
    to_ring = _OFFS[:, 0] * rcols + _OFFS[:, 1]
    side_r = _OFFS[:, 0] * rcols
    side_c = _OFFS[:, 1].copy()
    width = 0.25 * (_STEP.min() * 0.5 * (lo + lo))
    n_buckets = 1 << int((_STEP.max() * 0.5 * (hi + hi)) / width + 3).bit_length()
    pdest = (dest // cols + 1) * rcols + dest % cols + 1
    unit = bool(lo == 1.0 and hi == 1.0)
    out = []
    for heap in (True, False):
        dist = np.full(len(ring), np.inf)
        dist[pdest] = 0.0
        done = np.zeros(len(ring), dtype=bool)
        nxt = np.arange(len(ring))
        args = (dist, done, nxt, ring, pcost, to_ring, side_r, side_c, _STEP, pdest, unit)
        if heap:
            kernels._settle_heap(*args)
        else:
            # Stale entries from an earlier search must not matter: the queue starts full
            # of garbage.
            node = np.full(8 * len(ring) + 1, 7, dtype=np.int64)
            link = np.full(8 * len(ring) + 1, 3, dtype=np.int64)
            kernels._settle_buckets(*args, width, n_buckets, node, link)
        out.append(kernels.unpad_field(dist, nxt, rows, cols))
    return out[0], out[1]


@pytest.mark.parametrize("seed", range(8))
def test_flow_field_buckets_give_the_heap_result(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(5, 60)), int(rng.integers(5, 60))
    free = rng.random((rows, cols)) > rng.uniform(0.0, 0.4)
    cost = (
        np.ones((rows, cols)),
        1.0 + rng.integers(0, 3, (rows, cols)) / 2,  # many ties
        1.0 + 0.5 * rng.random((rows, cols)),  # the noisy-A* costs
        rng.uniform(0.2, 3.0, (rows, cols)),
    )[seed % 4]
    dest_rc = (int(rng.integers(rows)), int(rng.integers(cols)))
    free[dest_rc] = True
    dest = dest_rc[0] * cols + dest_rc[1]
    (hd, hn), (bd, bn) = _settle_both(free, cost, dest)
    assert hd.tobytes() == bd.tobytes() and hn.tobytes() == bn.tobytes()
    field = FlowField(free, dest_rc, cost)
    assert field.dist.ravel().tobytes() == bd.tobytes()
    assert field.next_flat.tobytes() == bn.tobytes()


def test_flow_field_with_costs_far_apart_takes_the_heap() -> None:
    """Costs 10^4 apart would need too many buckets: the heap's answer is the fixpoint."""
    rng = np.random.default_rng(5)
    rows, cols = 20, 25
    free = rng.random((rows, cols)) > 0.15
    cost = 10.0 ** rng.uniform(-2, 2, (rows, cols))
    free[3, 4] = True
    field = FlowField(free, (3, 4), cost)
    for r, c in zip(*np.nonzero(field.reachable), strict=True):
        if (r, c) == (3, 4):
            continue
        best = math.inf
        for (dr, dc), step in zip(_OFFS, _STEP, strict=True):
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols and free[nr, nc]):
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            best = min(best, field.dist[nr, nc] + step * 0.5 * (cost[r, c] + cost[nr, nc]))
        assert field.dist[r, c] == best


def _placed_in_python(crowd: Crowd, keep_clear: list, keep_m: float) -> dict:
    """What Crowd._place placed before its loop was compiled: the reference, drawing from
    ``crowd.rng`` with numpy's own calls (``rng.choice`` for the model)."""
    cfg, rng, n, plan, g = crowd.cfg, crowd.rng, crowd.n, crowd.plan, crowd.grid
    n_stand = round(n * cfg.standing_group_fraction)
    n_walk_g = min(round(n * cfg.walking_group_fraction), n - n_stand)
    sizes: list[tuple[int, bool]] = []
    for total, standing in ((n_stand, True), (n_walk_g, False)):
        left = total
        while left >= cfg.group_size_min:
            s = min(int(rng.integers(cfg.group_size_min, cfg.group_size_max + 1)), left)
            if s < cfg.group_size_min:
                break
            sizes.append((s, standing))
            left -= s
    sizes += [(1, False)] * (n - sum(s for s, _ in sizes))
    w = np.array([cfg.weight_astar, cfg.weight_sfm, cfg.weight_orca], float)
    out = {k: np.zeros(n, dtype=t) for k, t in [("model", np.int64), ("dest_k", np.int64)]}
    out |= {"pos": np.zeros((n, 2)), "offset": np.zeros((n, 2)), "speed": np.zeros(n)}
    out |= {"standing": np.zeros(n, dtype=bool), "group_of": np.full(n, -1, dtype=np.int64)}
    groups: list[np.ndarray] = []
    rows, cols = g.cells.shape
    i = 0
    for size, standing in sizes:
        for _ in range(200):
            c = plan.random_free(rng) + rng.uniform(-0.2, 0.2, 2) * plan.cell_m
            if size == 1:
                pts = c[None, :]
            else:
                ring = 0.45 + 0.1 * size if standing else 0.35 + 0.08 * size
                ang = rng.uniform(0, 2 * np.pi) + np.arange(size) * 2 * np.pi / size
                pts = c + ring * np.stack([np.cos(ang), np.sin(ang)], 1)
            if all(math.dist(p, q) >= keep_m for p in pts.tolist() for q in keep_clear) and (
                kernels.fits(pts, out["pos"], i, crowd.radius_m + 0.02,
                             2 * crowd.radius_m + 0.1, g.nearest_squares,
                             float(g.resolution_m), rows, cols)
            ):  # fmt: skip
                break
        else:
            raise AssertionError("the reference placed fewer")
        out["pos"][i : i + size] = pts
        model = int(rng.choice(3, p=w / w.sum()))
        out["model"][i : i + size] = model
        out["speed"][i : i + size] = rng.uniform(cfg.speed_min_mps, cfg.speed_max_mps)
        out["dest_k"][i : i + size] = int(rng.integers(len(crowd.destinations)))
        jit = rng.normal(0.0, cfg.waypoint_noise_m, (size, 2))
        out["offset"][i : i + size] = jit if model == 0 else 0.0
        out["standing"][i : i + size] = standing
        if size > 1:
            out["group_of"][i : i + size] = len(groups)
            groups.append(np.arange(i, i + size))
        i += size
    out["groups"] = np.concatenate(groups) if groups else np.zeros(0, dtype=np.int64)
    return out


@pytest.mark.parametrize("name", ["env-1", "env-2", "env-3", "cog-complex", "cog-simple"])
@pytest.mark.parametrize(
    "weights", [(1, 1, 1), (0, 0, 1), (1, 0, 0), (0, 1, 1), (3, 1, 2), (0.2, 0.5, 0.3)]
)
def test_compiled_placement_places_and_draws_as_the_python_loop(
    name: str, weights: tuple[float, float, float]
) -> None:
    """kernels.place_people (numba's Generator methods on numpy's bit generator) against
    the Python loop it replaced: the same people, models (``rng.choice`` there), speeds,
    destinations, offsets, standing and walking groups, and the generator left in the same
    state."""
    cfg = get_scenario(name).config
    people = replace(
        cfg.people, weight_astar=weights[0], weight_sfm=weights[1], weight_orca=weights[2]
    )
    sim = Simulator(replace(cfg, people=people), seed=0)
    keep = [sim.agent_xy, sim.goal_xy]
    for seed in range(6):
        crowd = sim.crowd
        crowd.rng = np.random.default_rng(seed)
        ref = _placed_in_python(crowd, [tuple(q) for q in keep], 1.3)
        state = crowd.rng.bit_generator.state
        crowd.rng = np.random.default_rng(seed)
        for k in ("pos", "offset", "speed", "model", "dest_k", "standing"):
            getattr(crowd, k)[...] = 0
        crowd.group_of[...] = -1
        crowd.groups = []
        crowd._place(keep, 1.3)
        groups = np.concatenate(crowd.groups) if crowd.groups else np.zeros(0, dtype=np.int64)
        for k, v in ref.items():
            got = groups if k == "groups" else getattr(crowd, k)
            assert got.tobytes() == v.tobytes(), k
        assert crowd.rng.bit_generator.state == state


def test_a_crowd_with_no_room_is_refused_with_the_count_placed() -> None:
    cfg = get_scenario("env-1").config
    with pytest.raises(PlacementError, match=r"could place only \d+ of 5000 people"):
        Simulator(replace(cfg, people=replace(cfg.people, n_dynamic=5000)), seed=0)


def test_goal_distances_follow_a_robot_moved_between_steps() -> None:
    sim = Simulator(get_scenario("env-1").config, seed=2)
    sim.step(0)
    moved = sim.grid.center_of(*np.nonzero(sim._world.path_mask))[7]
    sim.agent_xy = moved.copy()
    info = sim.step(8)  # stay
    assert info.prev_dist_to_goal_m == float(np.hypot(*(sim.goal_xy - moved)))
    assert info.prev_geo_dist_to_goal_m == sim.goal_path.geodesic_m(moved)
    assert info.dist_to_goal_m == info.prev_dist_to_goal_m


def test_first_blocked_is_kind_at_point_along_the_move() -> None:
    rng = np.random.default_rng(1)
    cells = rng.choice(np.array([FREE, FREE, FREE, WALL, STATIC], dtype=np.int8), (30, 40))
    g = GridMap(cells, 0.1)
    for _ in range(500):
        x, y = rng.uniform(-0.3, [4.3, 3.3])
        dx, dy = int(rng.integers(-1, 2)), int(rng.integers(-1, 2))
        n = int(rng.integers(1, 7))
        want = FREE
        for k in range(1, n + 1):
            kind = g.kind_at_point(x + dx * (k * 0.1), y + dy * (k * 0.1))
            if kind != FREE:
                want = kind
                break
        assert g.first_blocked(x, y, dx, dy, n) == want


def test_one_free_region_is_the_label_count() -> None:
    rng = np.random.default_rng(2)
    eight = np.ones((3, 3), dtype=bool)
    for _ in range(300):
        cells = (rng.random((12, 15)) < rng.uniform(0.1, 0.5)).astype(np.int8) * STATIC
        s = int(rng.integers(1, 4))
        r, c = int(rng.integers(0, 12 - s + 1)), int(rng.integers(0, 15 - s + 1))
        trial = cells.copy()
        trial[r : r + s, c : c + s] = STATIC
        _, n = ndimage.label(trial == FREE, structure=eight)
        want = bool((cells[r : r + s, c : c + s] == FREE).all() and n == 1)
        assert kernels.one_free_region(cells, r, c, s, FREE) == want


def test_nearest_squares_is_the_numpy_construction() -> None:
    rng = np.random.default_rng(3)
    cells = (rng.random((17, 23)) < 0.1).astype(np.int8)
    g = GridMap(cells, 0.25)
    _, idx = ndimage.distance_transform_edt(cells == FREE, return_indices=True)
    neigh = np.array([(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)])
    rr, cc = np.mgrid[0:17, 0:23]
    nr = np.clip(rr[..., None] + neigh[:, 0], 0, 16)
    nc = np.clip(cc[..., None] + neigh[:, 1], 0, 22)
    want = np.stack([idx[1][nr, nc] * 0.25, idx[0][nr, nc] * 0.25], axis=-1).reshape(-1, 9, 2)
    assert g.nearest_squares.tobytes() == want.tobytes()


def test_standing_people_move_as_with_zero_velocity() -> None:
    g = GridMap(np.zeros((30, 30), dtype=np.int8), 0.1)
    rng = np.random.default_rng(4)
    pos = rng.uniform(0.5, 2.5, (9, 2))
    vel = rng.uniform(-1, 1, (9, 2))
    standing = rng.random(9) < 0.5
    zeroed = vel.copy()
    zeroed[standing] = 0.0
    wd, wu = np.full(9, np.inf), np.zeros((9, 2))
    want = kernels.move_people(pos, zeroed, 0.25, 0.3, g.nearest_squares, 0.1, 30, 30, wd, wu)
    new, v = np.empty_like(pos), np.empty_like(pos)
    wd2, wu2 = np.full(9, np.inf), np.zeros((9, 2))
    kernels.move_people_into(
        pos, vel, standing, 0.25, 0.3, g.nearest_squares, 0.1, 30, 30, wd2, wu2, new, v
    )
    assert new.tobytes() == want[0].tobytes() and v.tobytes() == want[1].tobytes()
    assert wd2.tobytes() == wd.tobytes() and wu2.tobytes() == wu.tobytes()


@pytest.mark.parametrize("name", ["env-1", "env-3", "cog-complex"])
def test_people_stepped_ahead_move_and_draw_as_stepped_in_turn(name: str) -> None:
    """Simulator.step_ahead moves the people of the next step early (the helper does it while
    the learner runs the policy): what each step shows, and every draw, are unchanged."""
    _stepped_ahead_as_in_turn(name)


def test_a_step_ahead_that_draws_once_more_is_caught(monkeypatch) -> None:
    """The check above fails for a step_ahead that draws one number more than the step."""
    step_ahead = Crowd.step_ahead

    def drawing_once_more(self, dt_s: float) -> bool:
        done = step_ahead(self, dt_s)
        if done:
            self.rng.random()
        return done

    monkeypatch.setattr(Crowd, "step_ahead", drawing_once_more)
    with pytest.raises(AssertionError):
        _stepped_ahead_as_in_turn("env-3")


def _stepped_ahead_as_in_turn(name: str) -> None:
    cfg = get_scenario(name).config
    assert not cfg.people.react_to_robot
    plain, early = Simulator(cfg, seed=3), Simulator(cfg, seed=3)
    actions = np.random.default_rng(0).integers(0, 9, 80)
    for a in actions:
        pos, vel = early.crowd.pos.copy(), early.crowd.vel.copy()
        assert early.step_ahead()
        assert not early.step_ahead()  # once per step
        assert early.crowd.pos.tobytes() == pos.tobytes()  # still this step's people
        assert early.crowd.vel.tobytes() == vel.tobytes()
        want, got = plain.step(int(a)), early.step(int(a))
        assert vars(got).keys() == vars(want).keys()
        for k, v in vars(want).items():
            assert np.asarray(getattr(got, k)).tobytes() == np.asarray(v).tobytes(), k
        assert early.crowd.pos.tobytes() == plain.crowd.pos.tobytes()
        assert early.last_scan.tobytes() == plain.last_scan.tobytes()
        if want.reached_goal or want.timeout:
            plain.reset()
            early.reset()
    assert early.rng.bit_generator.state == plain.rng.bit_generator.state


@pytest.mark.parametrize("seed", [None, 8])
def test_a_reset_drops_a_step_worked_out_ahead_and_its_draws(seed) -> None:
    """A reset after step_ahead starts the episode a reset without it starts (a reset without
    a seed goes on with the same generator, so the early step's draws are given back)."""
    cfg = get_scenario("env-3").config
    plain, early = Simulator(cfg, seed=3), Simulator(cfg, seed=3)
    for k in range(300):  # until a step worked out ahead draws (someone arrives in it)
        arrived = early.crowd.arrivals
        assert early.step_ahead()
        if early.crowd.arrivals > arrived:
            break
        plain.step(k % 9)
        early.step(k % 9)
    else:
        raise AssertionError("nobody arrived in 300 steps")
    assert early.rng.bit_generator.state != plain.rng.bit_generator.state  # it drew
    plain.reset(seed)
    early.reset(seed)
    assert early.rng.bit_generator.state == plain.rng.bit_generator.state
    assert early.agent_xy.tobytes() == plain.agent_xy.tobytes()
    for k in range(30):
        want, got = plain.step(k % 9), early.step(k % 9)
        assert early.crowd.pos.tobytes() == plain.crowd.pos.tobytes()
        assert got.people_gap_m.tobytes() == want.people_gap_m.tobytes()


def test_people_who_react_to_the_robot_are_not_stepped_ahead() -> None:
    cfg = override(get_scenario("cog-simple").config, {"people": {"react_to_robot": True}})
    sim = Simulator(cfg, seed=1)
    assert not sim.step_ahead()


def test_a_step_worked_out_ahead_raises_at_the_step(monkeypatch) -> None:
    sim = Simulator(get_scenario("cog-simple").config, seed=1)
    pos = sim.crowd.pos.copy()

    def boom(n_sub: int, h: float) -> None:
        raise RuntimeError("the people's step failed")

    monkeypatch.setattr(sim.crowd, "_advance", boom)
    assert sim.step_ahead()  # the failure is kept for the step it belongs to
    assert sim.crowd.pos.tobytes() == pos.tobytes()
    with pytest.raises(RuntimeError, match="people's step failed"):
        sim.step(0)


@pytest.mark.parametrize("name", ["env-1", "env-2", "env-3", "cog-complex", "cog-simple"])
@pytest.mark.parametrize("react", [False, True])
@pytest.mark.parametrize("weights", [None, (0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)])
def test_the_compiled_crowd_step_is_the_step_kernel_by_kernel(
    name: str, react: bool, weights: tuple[float, float, float] | None
) -> None:
    """sango_sim.pedestrians.crowd_step against the substeps it replaced, run one kernel at
    a time with the arrivals' draws made by numpy (tests/sim/crowd_reference.py): the same
    positions, velocities, destinations, offsets, noisy fields, arrivals and generator state
    after every step, with and without a robot the people react to."""
    cfg = get_scenario(name).config
    people = replace(cfg.people, react_to_robot=react)
    if weights is not None:
        people = replace(
            people, weight_astar=weights[0], weight_sfm=weights[1], weight_orca=weights[2]
        )
    cfg = replace(cfg, people=people)
    fast, ref = Simulator(cfg, seed=4), Simulator(cfg, seed=4)
    rng = np.random.default_rng(4)
    arrivals = fast.crowd.arrivals
    for t in range(160):
        robot = fast.agent_xy + rng.uniform(-3, 3, 2)
        robot_vel = rng.uniform(-1, 1, 2)
        fast.crowd.step(cfg.dt_s, robot, robot_vel)
        reference_step(ref.crowd, cfg.dt_s, robot, robot_vel)
        assert crowd_state(fast.crowd) == crowd_state(ref.crowd), t
    assert fast.crowd.arrivals > arrivals or name == "cog-simple"  # new destinations drawn


def _twins(name: str, **people: object) -> tuple[Simulator, Simulator]:
    cfg = get_scenario(name).config
    cfg = replace(cfg, people=replace(cfg.people, **people))
    return Simulator(cfg, seed=5), Simulator(cfg, seed=5)


def test_one_destination_means_no_arrivals_and_no_draws(monkeypatch) -> None:
    """With a single destination nobody takes a new one (nothing is drawn), as before."""
    monkeypatch.setattr(crowd_module, "N_DESTINATIONS", 1)
    fast, ref = _twins("env-2")
    assert len(fast.crowd.destinations) == 1
    for t in range(150):
        fast.crowd.step(fast.config.dt_s)
        reference_step(ref.crowd, ref.config.dt_s)
        assert crowd_state(fast.crowd) == crowd_state(ref.crowd), t
    assert fast.crowd.arrivals == 0


def test_arrivals_are_checked_once_a_substep() -> None:
    """Every destination at one point: a person who arrives takes another destination at the
    same point, and must not be counted as arriving again until the next substep (the
    compiled step resumes past the substep's arrival check)."""
    fast, ref = _twins("env-1", weight_astar=0.0)  # no noisy fields: destinations are free
    for sim in (fast, ref):
        c = sim.crowd
        c.destinations[:] = c.destinations[0]
        c.pos[c._moving[:3]] = c.destinations[0]  # three arrive at the first substep
    for t in range(40):
        fast.crowd.step(fast.config.dt_s)
        reference_step(ref.crowd, ref.config.dt_s)
        assert crowd_state(fast.crowd) == crowd_state(ref.crowd), t
    assert fast.crowd.arrivals >= 3


def test_the_compiled_step_in_the_simulator_with_resets() -> None:
    """Simulator.step's plumbing (the robot's position and velocity for people who react to
    it) and resets, with the crowd stepped by the compiled step and by the reference."""
    fast, ref = _twins("env-1", react_to_robot=True)
    rng = np.random.default_rng(5)

    def by_reference(sim: Simulator) -> None:
        c = sim.crowd
        c.step = lambda dt, xy=None, vel=None: reference_step(c, dt, xy, vel)  # type: ignore[method-assign]

    by_reference(ref)
    for t in range(300):
        a = int(rng.integers(9))
        i, j = fast.step(a), ref.step(a)
        assert crowd_state(fast.crowd) == crowd_state(ref.crowd), t
        assert i.people_gap_m.tobytes() == j.people_gap_m.tobytes()
        if i.reached_goal or i.timeout or t % 70 == 69:
            fast.reset()
            ref.reset()
            by_reference(ref)


def test_the_waypoint_kept_for_the_step_follows_the_robot_goal_and_lookahead() -> None:
    sim = Simulator(get_scenario("env-1").config, seed=3)
    gp = sim.goal_path
    first = sim.waypoint(1.0)
    first[:] = -1.0  # a caller's copy: changing it changes nothing kept
    assert sim.waypoint(1.0).tobytes() == gp.waypoint(sim.agent_xy, 1.0).tobytes()
    assert sim.waypoint(2.0).tobytes() == gp.waypoint(sim.agent_xy, 2.0).tobytes()
    sim.agent_xy = sim.grid.center_of(*np.nonzero(sim._world.path_mask))[11]
    assert sim.waypoint(1.0).tobytes() == gp.waypoint(sim.agent_xy, 1.0).tobytes()
    sim.reset(seed=9)  # a new goal, a new goal path
    assert sim.goal_path is not gp
    assert sim.waypoint(1.0).tobytes() == sim.goal_path.waypoint(sim.agent_xy, 1.0).tobytes()


def test_the_compiled_crowd_steps_cache_goes_stale_with_its_callees() -> None:
    """crowd_step's machine code holds the kernels it calls, in two other files: its disk
    cache is stamped with theirs too, so an edit there recompiles it (numba alone would
    compare only crowd_step.py's own stamp)."""
    import hashlib
    from pathlib import Path

    from sango_sim.pedestrians import crowd_step as cs
    from sango_sim.pedestrians import rvo2

    stamp = cs.crowd_step._cache._cache_file._source_stamp
    deps = [hashlib.sha256(Path(m.__file__).read_bytes()).digest() for m in (kernels, rvo2)]
    assert stamp[1] == tuple(deps)


def test_flow_field_refuses_a_queue_too_short_or_a_ring_not_a_power_of_two() -> None:
    """The bucket settling's queue entries come from its caller: too few would write past
    them; its ring's slots are a mask, so its size must be a power of two."""
    free = np.ones((4, 5), dtype=bool)
    ring, pcost, _, _ = kernels.pad_grid(free, np.ones((4, 5)))
    to_ring = _OFFS[:, 0] * 7 + _OFFS[:, 1]
    args = (
        np.zeros(len(ring)), np.zeros(len(ring), dtype=bool), np.arange(len(ring)), ring, pcost,
        to_ring, _OFFS[:, 0] * 7, _OFFS[:, 1].copy(), _STEP, 8, True, 0.25,
    )  # fmt: skip
    short = np.empty(8 * len(ring), dtype=np.int64)
    enough = np.empty(8 * len(ring) + 1, dtype=np.int64)
    with pytest.raises(ValueError, match="8 \\* padded cells"):
        kernels._settle_buckets(*args, 8, short, enough)
    with pytest.raises(ValueError, match="power of two"):
        kernels._settle_buckets(*args, 12, enough, enough.copy())
