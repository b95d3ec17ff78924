"""The predictive agent searches only the window of its lattice that ``horizon`` moves can
reach (:meth:`Lattice.window`); it must plan exactly as the search over the whole lattice."""

import numpy as np
import pytest
from numpy.typing import NDArray

from sango_grouping import GroupingConfig
from sango_policy.agents.predictive import PredictiveAgent
from sango_policy.lattice_search import GroupZones, Lattice, search
from sango_policy.world import SangoWorld, WorldConfig
from sango_sim.actions import STAY
from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator


def _full_search_action(agent: PredictiveAgent, lat: Lattice, world: SangoWorld) -> int:
    """The agent's move from a search over every node of the episode's lattice ``lat``."""
    sim = world.sim
    step_m = sim.config.agent.step_cells * sim.grid.resolution_m
    geo = lat.geodesic_m
    terminal = np.where(np.isfinite(geo), agent.step_cost * geo / step_m, np.inf)
    view = sim.last_info.in_view if sim.last_info is not None else np.arange(sim.crowd.n)
    pos, vel = sim.crowd.pos[view].copy(), sim.crowd.vel[view].copy()
    zones = GroupZones(GroupingConfig()) if agent.groups else None
    if zones is not None:
        zones.step(lat.nodes, pos)

    def people_at(t: int) -> NDArray[np.float64]:
        return pos + vel * ((t + 1) * sim.config.dt_s)

    _, actions = search(
        lat,
        lat.node_of(sim.agent_xy),
        people_at,
        agent.horizon,
        agent.step_cost,
        zones,
        before=pos,
        terminal=terminal,
    )
    return actions[0] if actions else STAY


def _probes(lat: Lattice, sim: Simulator, horizon: int, rng: np.random.Generator) -> list[int]:
    """Free nodes next to a wall or the lattice's edge (some move blocked) and nodes within
    the horizon of the goal: where windowing could go wrong."""
    free = np.isfinite(lat.geodesic_m)
    walled = np.nonzero(free & (lat.nb[:-1] < 0).any(axis=0))[0]  # the last move is STAY
    step_m = sim.config.agent.step_cells * sim.grid.resolution_m
    near = np.hypot(*(lat.nodes - sim.goal_xy).T) <= horizon * step_m
    near_goal = np.nonzero(free & near)[0]
    picks = [rng.choice(s, min(10, len(s)), replace=False) for s in (walled, near_goal)]
    return [int(k) for k in np.concatenate(picks)]


@pytest.mark.parametrize("groups", [False, True])
@pytest.mark.parametrize("scenario", ["env-1", "env-2", "env-3", "cog-complex"])
def test_the_window_plans_as_the_whole_lattice(scenario: str, groups: bool) -> None:
    """Along the agent's own episodes, and with the robot put next to walls and near the
    goal, the agent's move equals that of the full-lattice search."""
    world = SangoWorld(get_scenario(scenario).config, WorldConfig(), seed=0)
    agent = PredictiveAgent(step_cost=0.25, groups=groups)
    rng = np.random.default_rng(0)
    compared = probed = 0
    for seed in range(3):
        world.reset(seed)
        agent.reset(world.sim)
        lat = Lattice.of(world.sim)  # what the agent builds at its first act
        a = agent.act(world)
        assert a == _full_search_action(agent, lat, world)
        start_xy = world.sim.agent_xy.copy()
        for k in _probes(lat, world.sim, agent.horizon, rng):
            world.sim.agent_xy = lat.nodes[k].copy()
            assert agent.act(world) == _full_search_action(agent, lat, world), k
            probed += 1
        world.sim.agent_xy = start_xy
        for _ in range(30):
            info, _ = world.step(a)
            if info.reached_goal or info.timeout:
                break
            a = agent.act(world)
            assert a == _full_search_action(agent, lat, world)
            compared += 1
    assert compared >= 20 and probed >= 20


def test_window_is_the_lattice_around_the_start_in_order() -> None:
    """The window holds the nodes within ``radius`` king moves in their order, keeps the moves
    inside it and blocks those out of it (never aliasing the -1 of a blocked move)."""
    sim = Simulator(get_scenario("env-2").config, seed=3)
    sim.reset(3)
    lat = Lattice.of(sim)
    step_m = sim.config.agent.step_cells * sim.grid.resolution_m
    ij = np.rint((lat.nodes - lat.nodes[0]) / step_m).astype(np.int64)
    corners = [0, lat.nodes.shape[0] - 1, lat.shape[1] - 1, lat.shape[1] * (lat.shape[0] - 1)]
    starts = [*corners, lat.node_of(sim.agent_xy), lat.nodes.shape[0] // 2 + 3]
    for start in starts:
        for radius in (1, 3, 8):
            sub, s = lat.window(start, radius)
            idx = np.nonzero(np.abs(ij - ij[start]).max(axis=1) <= radius)[0]
            np.testing.assert_array_equal(sub.nodes, lat.nodes[idx])
            np.testing.assert_array_equal(sub.at_goal, lat.at_goal[idx])
            np.testing.assert_array_equal(sub.geodesic_m, lat.geodesic_m[idx])
            assert idx[s] == start and sub.shape[0] * sub.shape[1] == len(idx)
            full_nb = lat.nb[:, idx]
            inside = np.isin(full_nb, idx)
            np.testing.assert_array_equal(sub.nb >= 0, inside)
            np.testing.assert_array_equal(idx[sub.nb[inside]], full_nb[inside])
            for m in range(sub.nb.shape[0]):
                q = np.nonzero(sub.source[m] >= 0)[0]
                np.testing.assert_array_equal(sub.nb[m, sub.source[m, q]], q)
                assert len(q) == int((sub.nb[m] >= 0).sum())
    whole, s = lat.window(7, max(lat.shape))
    assert s == 7 and whole.shape == lat.shape
    for a, b in ((whole.nodes, lat.nodes), (whole.nb, lat.nb), (whole.source, lat.source)):
        np.testing.assert_array_equal(a, b)
