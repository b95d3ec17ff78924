"""King moves, blocked moves, people models, groups, respawn, determinism, bad configs."""

from dataclasses import replace

import numpy as np
import pytest

from sango_sim.actions import KING_MOVES, STAY, action_towards, move_delta
from sango_sim.config import PeopleConfig
from sango_sim.errors import ConfigError, PlacementError
from sango_sim.pedestrians import ASTAR, ORCA, SFM
from sango_sim.scenarios import SCENARIOS, get_scenario
from sango_sim.simulator import Simulator


def cog(**people) -> Simulator:
    cfg = get_scenario("cog-simple").config
    return Simulator(replace(cfg, people=replace(cfg.people, **people)), seed=4)


def test_king_moves_in_paper_order() -> None:
    assert KING_MOVES.tolist() == [
        [0, 1],
        [0, -1],
        [-1, 0],
        [1, 0],
        [1, 1],
        [-1, 1],
        [1, -1],
        [-1, -1],
        [0, 0],
    ]
    assert action_towards(1.0, 1.0) == 4 and action_towards(-1.0, 0.0) == 2
    with pytest.raises(ValueError, match="action"):
        move_delta(9)


def test_moves_and_blocked_moves() -> None:
    sim = cog(n_dynamic=0)
    res = sim.grid.resolution_m
    sim.agent_xy = np.array([1.5, 1.5])  # next to the boundary ring (row/col 0)
    info = sim.step(1)  # down into the boundary
    assert info.blocked == "boundary" and info.collision == "boundary"
    assert np.allclose(sim.agent_xy, [1.5, 1.5])
    info = sim.step(4)  # right-up: free
    assert info.collision == "none" and np.allclose(sim.agent_xy, [1.5 + res, 1.5 + res])
    rows, cols = np.nonzero(sim.grid.cells == 2)
    r, c = int(rows[0]), int(cols[0])
    sim.agent_xy = sim.grid.center_of(np.array([r]), np.array([c - 1]))[0]
    if sim.grid.cells[r, c - 1] == 0:
        info = sim.step(3)
        assert info.blocked == "static"


def test_dynamic_collision_is_reported_and_does_not_end_episode() -> None:
    sim = cog(n_dynamic=3)
    sim.crowd.pos[0] = sim.agent_xy + np.array([0.2, 0.0])
    sim.crowd.standing[0] = True
    info = sim.step(STAY)
    assert info.collision == "dynamic" and 0 in info.collided_people.tolist()
    assert not info.reached_goal and not info.timeout


@pytest.mark.parametrize("model", ["astar", "sfm", "orca"])
def test_people_never_inside_walls(model) -> None:
    weights = {f"weight_{m}": float(m == model) for m in ("astar", "sfm", "orca")}
    for name in ("cog-medium", "env-2"):
        cfg = get_scenario(name).config
        sim = Simulator(replace(cfg, people=replace(cfg.people, **weights)), seed=1)
        worst = np.inf
        for _ in range(300):
            sim.step(STAY)
            d, _ = sim.grid.obstacle_distance(sim.crowd.pos)
            worst = min(worst, float(d.min()))
        assert worst >= sim.crowd.radius_m - 1e-9, (name, worst)


def test_orca_people_keep_separation() -> None:
    cfg = get_scenario("env-1").config
    people = replace(
        cfg.people,
        weight_astar=0.0,
        weight_sfm=0.0,
        weight_orca=1.0,
        walking_group_fraction=0.0,
        standing_group_fraction=0.0,
    )
    sim = Simulator(replace(cfg, people=people), seed=2)
    assert (sim.crowd.model == ORCA).all()
    closest = np.inf
    overlapping = 0
    pairs = 0
    for _ in range(200):
        sim.step(STAY)
        p = sim.crowd.pos
        d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
        iu = np.triu_indices(len(p), 1)
        closest = min(closest, float(d[iu].min()))
        overlapping += int((d[iu] < 2 * sim.crowd.radius_m * 0.95).sum())
        pairs += len(iu[0])
    # ORCA keeps people apart; the wall constraint (sliding) can squeeze a pair briefly
    assert overlapping / pairs < 0.001
    assert closest >= sim.crowd.radius_m


def test_walking_groups_stay_together_and_respawn() -> None:
    cfg = get_scenario("cog-simple").config
    people = replace(
        cfg.people,
        n_dynamic=12,
        walking_group_fraction=1.0,
        standing_group_fraction=0.0,
        group_size_min=3,
        group_size_max=3,
    )
    sim = Simulator(replace(cfg, people=people, tau=10_000), seed=5)
    assert len(sim.crowd.groups) == 4
    spread = []
    for _ in range(300):
        sim.step(STAY)
        for idx in sim.crowd.groups:
            p = sim.crowd.pos[idx]
            spread.append(float(np.hypot(*(p - p.mean(0)).T).max()))
    # median spread of a walking group of three stays conversational; a follower that loses
    # sight of its leader behind an obstacle falls behind for a while (measured, not hidden)
    assert np.median(spread) < 1.5
    assert sim.crowd.arrivals >= 4  # groups reached destinations and took new ones
    moved = np.hypot(*sim.crowd.vel.T)
    assert (moved > 0.05).mean() > 0.5  # still walking at the end


@pytest.mark.parametrize("n", [3, 5, 7])
def test_group_shares_that_round_past_the_crowd_still_place_everyone(n: int) -> None:
    """Half standing, half walking: each share rounds up on its own (3 people: 2 + 2)."""
    sim = cog(n_dynamic=n, standing_group_fraction=0.5, walking_group_fraction=0.5)
    assert sim.crowd.pos.shape == (n, 2)
    sim.step(STAY)


def test_standing_groups_stand() -> None:
    sim = cog(n_dynamic=10, standing_group_fraction=1.0, walking_group_fraction=0.0)
    start = sim.crowd.pos.copy()
    for _ in range(20):
        sim.step(STAY)
    st = sim.crowd.standing
    assert st.sum() >= 8
    assert np.allclose(sim.crowd.pos[st], start[st])


def test_models_are_mixed() -> None:
    sim = Simulator(get_scenario("cog-complex").config, seed=0)
    assert {ASTAR, SFM, ORCA} <= set(sim.crowd.model.tolist())


@pytest.mark.parametrize("name", ["cog-complex", "env-2"])
def test_same_seed_same_trajectories(name) -> None:
    def run(seed: int) -> np.ndarray:
        sim = Simulator(get_scenario(name).config, seed=seed)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(60):
            sim.step(int(rng.integers(9)))
            out.append(np.concatenate([sim.agent_xy, sim.crowd.pos.ravel(), sim.last_scan]))
        return np.array(out)

    a, b, c = run(3), run(3), run(4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_start_goal_distance_and_reachability() -> None:
    for name in ("cog-complex", "env-2", "env-3"):
        sim = Simulator(get_scenario(name).config, seed=7)
        d = np.hypot(*(sim.goal_xy - sim.agent_xy))
        assert d >= sim.config.agent.min_start_goal_m
        assert np.isfinite(sim.shortest_path_m)


def test_too_many_people() -> None:
    cfg = get_scenario("env-1").config
    with pytest.raises(PlacementError, match="n_dynamic"):
        Simulator(replace(cfg, people=replace(cfg.people, n_dynamic=2000)), seed=0)


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"radius_m": 0.0}, "people.radius_m"),
        ({"speed_min_mps": -1.0}, "people.speed_min_mps"),
        ({"speed_min_mps": 2.0}, "speed_min_mps must be <="),
    ],
)
def test_bad_people_parameters(kw, match) -> None:
    with pytest.raises(ConfigError, match=match):
        replace(PeopleConfig(), **kw)


def test_every_scenario_builds() -> None:
    for name, sc in SCENARIOS.items():
        sim = Simulator(sc.config, seed=0)
        assert sim.crowd.n == sc.config.people.n_dynamic, name


@pytest.mark.parametrize("model", ["sfm", "orca"])
def test_people_who_react_to_the_robot_keep_away_from_it(model) -> None:
    """With react_to_robot, SFM and ORCA people touch a standing robot less often."""
    cfg = get_scenario("env-1").config
    weights = {"weight_astar": 0.0, "weight_sfm": float(model == "sfm"),
               "weight_orca": float(model == "orca")}  # fmt: skip
    contacts = {}
    for react in (False, True):
        people = replace(
            cfg.people,
            n_dynamic=40,
            walking_group_fraction=0.0,
            standing_group_fraction=0.0,
            react_to_robot=react,
            **weights,
        )
        total = 0
        for seed in range(3):
            sim = Simulator(replace(cfg, people=people, tau=10_000), seed=seed)
            for _ in range(150):
                total += sim.step(STAY).collision == "dynamic"
        contacts[react] = total
    assert contacts[False] > 10  # the invisible robot is walked into
    assert contacts[True] <= contacts[False] / 3
