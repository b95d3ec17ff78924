"""The policy node sees what the env sees: node-built and env-built observations are equal.

The node's path goes through every conversion of the graph: the sim node's messages, the
grouping node's tracker step and groups message, the policy node's decoding and assembly.
"""

from __future__ import annotations

import numpy as np
import pytest

from sango_grouping import GroupTracker
from sango_grouping_ros.grouping_node import group_step
from sango_msgs_py.grid_map import map_from_msg
from sango_msgs_py.groups import groups_from_msg, groups_to_msg
from sango_msgs_py.obstacles import obstacles_from_msg
from sango_msgs_py.odom import goal_from_msg, odom_from_msg
from sango_msgs_py.scan import scan_from_msg
from sango_msgs_py.stamps import NS_PER_S
from sango_policy.agents.greedy import greedy_move
from sango_policy.node_observation import StaticWorld
from sango_policy.observation import ObservationConfig, build_observation
from sango_policy.world import SangoWorld, WorldConfig, observation_input
from sango_policy_ros.policy_node import decoded_observation_input
from sango_sim.scenarios import get_scenario
from sango_sim_ros.sim_node import episode_messages, state_messages

pytestmark = pytest.mark.ros

LOOKAHEAD_M = ObservationConfig().waypoint_lookahead_m
VIEW_RANGE_M = 7.0  # the policy node's view_range_m default, the sim's lidar.view_range_m


def _node_side(
    world: SangoWorld,
    tracker: GroupTracker,
    static: StaticWorld | None,
    stamp_ns: int,
    vel: np.ndarray,
):
    """What the three nodes compute for the world's current state, through messages."""
    sim = world.sim
    map_msg, goal_msg = episode_messages(sim, 0)
    odom_msg, scan_msg, obstacles_msg = state_messages(sim, vel, stamp_ns)
    # grouping node
    obstacles = obstacles_from_msg(obstacles_msg)
    odom = odom_from_msg(odom_msg)
    groups, xy = group_step(tracker, obstacles, odom.xy, stamp_ns / NS_PER_S)
    groups_msg = groups_to_msg(
        groups, stamp_ns, lambda g: xy[list(g.members)] if g.visible else None
    )
    # policy node
    grid, goal, scan = map_from_msg(map_msg), goal_from_msg(goal_msg), scan_from_msg(scan_msg)
    if static is None:
        static = StaticWorld(
            grid.cells,
            grid.resolution_m,
            goal.xy,
            scan.ranges.size,
            scan.range_max_m,
            sim.config.agent.clearance_m,
        )
    decoded = groups_from_msg(groups_msg)
    inp = decoded_observation_input(
        static,
        scan,
        odom_from_msg(odom_msg),
        obstacles_from_msg(obstacles_msg),
        decoded,
        VIEW_RANGE_M,
        LOOKAHEAD_M,
        sim.config.agent.step_cells * grid.resolution_m,
        scan.scan_time_s,  # what the policy node uses: the sim sends its step period
    )
    assert scan.scan_time_s == sim.config.dt_s
    return inp, static, decoded


@pytest.mark.parametrize("scenario", ["env-1", "cog-complex", "mosang-complex"])
def test_node_and_env_observations_are_identical(scenario: str) -> None:
    world = SangoWorld(get_scenario(scenario).config, WorldConfig(grouping=True), seed=11)
    tracker = GroupTracker(world.cfg.grouping_cfg)
    dt_ns = round(world.sim.config.dt_s * NS_PER_S)
    cfg = ObservationConfig()
    moves = ObservationConfig(move_features=True)
    rng = np.random.default_rng(5)
    static = None
    prev = world.sim.agent_xy.copy()
    saw_groups = False
    for k in range(30):
        sim = world.sim
        vel = (sim.agent_xy - prev) / sim.config.dt_s
        prev = sim.agent_xy.copy()
        node_inp, static, decoded = _node_side(world, tracker, static, k * dt_ns, vel)
        env_inp = observation_input(sim, world.groups, LOOKAHEAD_M)
        visible_env = [g for g in world.groups if g.visible]
        visible_node = [g for g in decoded.groups if g.visible]
        assert [(g.members, g.core, g.centroid, g.radius_m) for g in visible_env] == [
            (g.members, g.core, g.centroid, g.radius_m) for g in visible_node
        ]
        saw_groups |= bool(visible_env)
        assert np.array_equal(node_inp.waypoint_xy, env_inp.waypoint_xy)
        assert np.array_equal(node_inp.static_scan, env_inp.static_scan)
        env_obs = world.observe()  # exactly what the Gymnasium env returns
        for grouping, c in ((True, cfg), (False, cfg), (True, moves), (False, moves)):
            a = build_observation(node_inp, c, grouping)
            b = env_obs if c is cfg and grouping else build_observation(env_inp, c, grouping)
            assert a.keys() == b.keys()
            for key in a:
                assert np.array_equal(a[key], b[key]), (scenario, k, key)
        # move mostly towards the goal so the agent meets people and walls
        greedy = greedy_move(env_inp, 8.0, 0.6)
        assert greedy_move(node_inp, 8.0, 0.6) == greedy
        move = greedy if rng.random() < 0.7 else int(rng.integers(9))
        world.step(move)
    assert saw_groups or scenario != "mosang-complex"
