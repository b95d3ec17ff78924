"""The compiled RVO2 step (sango_sim.pedestrians.rvo2) against RVO2 itself, through the pyrvo
bindings: every velocity and position bit for bit, on random crowds (tree splits, full
neighbour lists, overlapping agents, direction-only linear programs), on lattices (ties in
distance), on parallel constraints, and on the simulator's own crowds over whole episodes."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pyrvo
import pytest
from crowd_reference import crowd_state, reference_step

from sango_sim.pedestrians import crowd as crowd_module
from sango_sim.pedestrians import rvo2
from sango_sim.pedestrians.orca import OrcaCrowd
from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator


def _pair(
    pos: np.ndarray,
    max_speed: np.ndarray,
    passive: np.ndarray,
    neighbor_dist: float,
    max_neighbors: int,
    horizon: float,
    radius: float,
    dt: float,
) -> tuple[Any, rvo2.Rvo2State]:
    """The same agents in pyrvo's simulator and in an Rvo2State."""
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(dt)
    top = float(max_speed.max())
    sim.set_agent_defaults(neighbor_dist, max_neighbors, horizon, 1.0, radius, top, (0.0, 0.0))
    st = rvo2.Rvo2State(dt, neighbor_dist, max_neighbors, horizon, radius, top)
    for p in pos.tolist():
        assert sim.add_agent(tuple(p)) == st.add_agent(p)
    st.freeze()
    for i, v in enumerate(max_speed.tolist()):
        sim.set_agent_max_speed(i, v)
    st.max_speed[:] = max_speed
    for i in np.nonzero(passive)[0].tolist():
        sim.set_agent_max_neighbors(i, 0)
        st.max_neighbors[i] = 0
    return sim, st


def _same_state(sim: Any, st: rvo2.Rvo2State) -> bool:
    m = len(st.pos)
    vel = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(m)], np.float32)
    pos = np.array([sim.get_agent_position(i).to_tuple() for i in range(m)], np.float32)
    return vel.tobytes() == st.vel.tobytes() and pos.tobytes() == st.pos.tobytes()


@pytest.mark.parametrize("seed", range(12))
def test_random_crowds_step_as_rvo2(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 90))
    # Small halls pack people closer than two radii (the collision branch); large ones
    # give trees many levels deep.
    side = float(rng.uniform(2.0, 25.0))
    pos = rng.uniform(0.0, side, (n, 2))
    if seed % 3 == 0:
        pos[: n // 4] = pos[0]  # several people on one spot: ties in distance and in the tree
    sim, st = _pair(
        pos,
        rng.uniform(0.3, 2.0, n),
        rng.random(n) < 0.3,
        float(rng.uniform(1.0, 6.0)),
        int(rng.integers(1, 12)),  # often fewer than the people in range: full lists
        float(rng.uniform(0.5, 5.0)),
        float(rng.uniform(0.2, 0.5)),
        float(rng.choice([0.1, 0.25])),
    )
    for t in range(80):
        if t % 8 == 0:
            for i in range(n):
                v = tuple(rng.uniform(-2.0, 2.0, 2).tolist())
                sim.set_agent_pref_velocity(i, v)
                st.pref[i] = v
        if t % 20 == 10:  # positions and velocities set from outside, as the crowd does
            for i in rng.choice(n, size=max(1, n // 3), replace=False).tolist():
                p = tuple(rng.uniform(0.0, side, 2).tolist())
                v = tuple(rng.uniform(-1.0, 1.0, 2).tolist())
                sim.set_agent_position(i, p)
                sim.set_agent_velocity(i, v)
                st.pos[i] = p
                st.vel[i] = v
        sim.do_step()
        st.step()
        assert _same_state(sim, st), f"step {t}"


@pytest.mark.parametrize("seed", range(3))
def test_ties_and_the_trees_kept_order_step_as_rvo2(seed: int) -> None:
    """People on a lattice are at many exactly equal distances: which of two equally near
    neighbours comes first depends on the tree's visiting order, which depends on the agent
    order the previous build left. Shuffled onto the lattice every step, with few neighbours
    each, any other order shows."""
    rng = np.random.default_rng(100 + seed)
    lattice = np.array([(x, y) for x in range(7) for y in range(7)], dtype=float)
    n = len(lattice)
    sim, st = _pair(lattice, np.full(n, 1.5), np.zeros(n, bool), 1.6, 3, 2.0, 0.3, 0.25)
    for t in range(30):
        for i, p in enumerate(lattice[rng.permutation(n)].tolist()):
            v = tuple(rng.uniform(-1.0, 1.0, 2).tolist())
            sim.set_agent_position(i, p)
            sim.set_agent_velocity(i, v)
            sim.set_agent_pref_velocity(i, v)
            st.pos[i], st.vel[i], st.pref[i] = p, v, v
        sim.do_step()
        st.step()
        assert _same_state(sim, st), f"step {t}"


@pytest.mark.parametrize("seed", range(4))
def test_parallel_half_planes_step_as_rvo2(seed: int) -> None:
    """Constraints that are parallel: an agent between two neighbours mirrored about it (its
    half-planes face each other), and pairs of neighbours on one spot (the same half-plane
    twice), in crowds dense enough that linear program 3 runs."""
    rng = np.random.default_rng(200 + seed)
    rows = []
    for _ in range(6):
        c = rng.uniform(0.0, 8.0, 2)
        d = rng.uniform(0.35, 0.9) * np.array([1.0, 0.0])
        rows += [c, c + d, c - d, c + 0.1 * d[::-1], c + 0.1 * d[::-1]]
    # A knot: people on two spots inside each other's radius, ringed by more at arm's length;
    # no velocity satisfies every half-plane, so linear program 3 runs over repeated ones.
    knot = rng.uniform(10.0, 12.0, 2)
    rows += [knot] * 3 + [knot + np.array([0.2, 0.0])] * 3
    rows += [knot + 0.45 * np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0, 6.0, 8)]
    pos = np.array(rows)
    n = len(pos)
    sim, st = _pair(pos, np.full(n, 1.2), np.zeros(n, bool), 3.0, 10, 2.0, 0.3, 0.25)
    for i in range(n):
        v = (0.0, 0.8) if i % 5 == 0 else tuple(rng.uniform(-1.0, 1.0, 2).tolist())
        sim.set_agent_pref_velocity(i, v)
        sim.set_agent_velocity(i, v)
        st.pref[i] = v
        st.vel[i] = v
    for t in range(40):
        sim.do_step()
        st.step()
        assert _same_state(sim, st), f"step {t}"


def test_an_empty_simulation_and_a_lone_agent() -> None:
    st = rvo2.Rvo2State(0.25, 3.0, 10, 2.0, 0.3, 1.0)
    st.freeze()
    st.step()  # nothing to do
    sim, one = _pair(np.zeros((1, 2)), np.array([1.0]), np.zeros(1, bool), 3.0, 10, 2.0, 0.3, 0.25)
    sim.set_agent_pref_velocity(0, (3.0, 4.0))  # above the maximum speed: scaled down
    one.pref[0] = (3.0, 4.0)
    sim.do_step()
    one.step()
    assert _same_state(sim, one)
    with pytest.raises(RuntimeError, match="before the first step"):
        one.add_agent((1.0, 1.0))


def _every_call(
    sim: Any,
    robot_id: int | None,
    pos: np.ndarray,
    vel: np.ndarray,
    v_pref: np.ndarray,
    orca_idx: np.ndarray,
    robot: Any,
) -> np.ndarray:
    """One ORCA substep through pyrvo, as the crowd's ORCA used to make it: each person's
    position and velocity, the robot's when given, each ORCA person's preferred velocity;
    each ORCA person's new velocity read back."""
    for i, (p, v) in enumerate(zip(pos.tolist(), vel.tolist(), strict=True)):
        sim.set_agent_position(i, p)
        sim.set_agent_velocity(i, v)
    if robot_id is not None and robot is not None:
        sim.set_agent_position(robot_id, robot[0])
        sim.set_agent_velocity(robot_id, robot[1])
    for i, v in zip(orca_idx.tolist(), v_pref[orca_idx].tolist(), strict=True):
        sim.set_agent_pref_velocity(i, v)
    sim.do_step()
    got = [sim.get_agent_velocity(i).to_tuple() for i in orca_idx.tolist()]
    return np.array(got, dtype=float).reshape(-1, 2)


class _Checked:
    """The crowd's ORCA, run beside pyrvo's simulator set up as it was; they must agree."""

    substeps = 0

    def __init__(
        self,
        pos: np.ndarray,
        max_speed: np.ndarray,
        orca_idx: np.ndarray,
        radius_m: float,
        cfg: Any,
        dt_s: float,
        robot_radius_m: float | None = None,
    ) -> None:
        self.fast = OrcaCrowd(pos, max_speed, orca_idx, radius_m, cfg, dt_s, robot_radius_m)
        self.state, self.robot_args = self.fast.state, self.fast.robot_args  # for crowd_step
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(float(dt_s))
        sim.set_agent_defaults(
            cfg.orca_neighbor_dist_m, cfg.orca_max_neighbors, cfg.orca_time_horizon_s, 1.0,
            float(radius_m) + 0.02, float(np.max(max_speed, initial=1.0)), (0.0, 0.0),
        )  # fmt: skip
        for p in pos.tolist():
            sim.add_agent(tuple(p))
        for i, v in enumerate(np.asarray(max_speed, float).tolist()):
            sim.set_agent_max_speed(i, v)
        for i in np.setdiff1d(np.arange(len(pos)), orca_idx).tolist():
            sim.set_agent_max_neighbors(i, 0)
        self.robot_id = None
        if robot_radius_m is not None:
            self.robot_id = sim.add_agent((0.0, 0.0))
            sim.set_agent_max_neighbors(self.robot_id, 0)
            sim.set_agent_radius(self.robot_id, float(robot_radius_m) + 0.02)
        self.sim = sim

    def velocities(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        v_pref: np.ndarray,
        orca_idx: np.ndarray,
        robot: Any = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        want = _every_call(self.sim, self.robot_id, pos, vel, v_pref, orca_idx, robot)
        got = self.fast.velocities(pos, vel, v_pref, orca_idx, robot, out)
        rows = got[orca_idx] if out is not None else got
        assert rows.tobytes() == want.tobytes()
        _Checked.substeps += 1
        return got


@pytest.mark.parametrize(
    "name, react, weights",
    [
        ("env-2", False, None),
        ("env-1", True, None),
        ("env-3", True, (0.0, 0.0, 1.0)),  # everyone ORCA: dense neighbourhoods
        ("cog-complex", True, (1.0, 1.0, 2.0)),
    ],
)
def test_the_crowds_orca_is_rvo2s(
    monkeypatch: pytest.MonkeyPatch, name: str, react: bool, weights: Any
) -> None:
    cfg = get_scenario(name).config
    people = replace(cfg.people, react_to_robot=react)
    if weights is not None:
        people = replace(
            people, weight_astar=weights[0], weight_sfm=weights[1], weight_orca=weights[2]
        )
    monkeypatch.setattr(crowd_module, "OrcaCrowd", _Checked)
    _Checked.substeps = 0
    cfg = replace(cfg, people=people)
    # The crowd's compiled step (fast) beside the same step run kernel by kernel (ref),
    # whose ORCA velocities _Checked compares with pyrvo's at every substep.
    fast, ref = Simulator(cfg, seed=3), Simulator(cfg, seed=3)
    rng = np.random.default_rng(3)
    for t in range(120):
        if t % 25 == 24:  # no robot given: the simulation keeps the one it holds
            fast.crowd.step(cfg.dt_s)
            reference_step(ref.crowd, cfg.dt_s)
        robot, robot_vel = fast.agent_xy + rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2)
        fast.crowd.step(cfg.dt_s, robot, robot_vel)
        reference_step(ref.crowd, cfg.dt_s, robot, robot_vel)
        assert crowd_state(fast.crowd) == crowd_state(ref.crowd), t
        if t == 60:
            fast.reset()
            ref.reset()
    assert _Checked.substeps > 100


def test_orca_velocities_without_out_are_the_orca_rows() -> None:
    cfg = get_scenario("env-2").config.people
    rng = np.random.default_rng(0)
    pos = rng.uniform(1, 6, (12, 2))
    orca_idx = np.array([0, 3, 4, 9])
    a = OrcaCrowd(pos, np.full(12, 1.3), orca_idx, 0.3, cfg, 0.25, 0.3)
    b = OrcaCrowd(pos, np.full(12, 1.3), orca_idx, 0.3, cfg, 0.25, 0.3)
    vel = np.zeros((12, 2))
    for k in range(6):
        v_pref = rng.uniform(-1, 1, (12, 2))
        robot = ((3.0 + 0.1 * k, 3.0), (0.2, 0.0))
        out = np.full((12, 2), 7.0)
        got = a.velocities(pos, vel, v_pref, orca_idx, robot)
        b.velocities(pos, vel, v_pref, orca_idx, robot, out)
        np.testing.assert_array_equal(got, out[orca_idx])
        rest = np.setdiff1d(np.arange(12), orca_idx)
        assert (out[rest] == 7.0).all()  # only the ORCA rows are written
        vel = np.zeros((12, 2))
        vel[orca_idx] = got
        pos = pos + 0.25 * vel


def test_wrong_shapes_are_refused_before_the_compiled_step() -> None:
    cfg = get_scenario("env-2").config.people
    pos = np.zeros((5, 2))
    orca = OrcaCrowd(pos, np.ones(5), np.array([0, 2]), 0.3, cfg, 0.25, 0.3)
    v = np.zeros((5, 2))
    with pytest.raises(ValueError, match="5 people"):
        orca.velocities(np.zeros((6, 2)), v, v, np.array([0, 2]))
    with pytest.raises(ValueError, match="one row per person"):
        orca.velocities(pos, v, v, np.array([0, 2]), out=np.zeros((4, 2)))
    with pytest.raises(ValueError, match="outside"):
        orca.velocities(pos, v, v, np.array([0, 5]))
