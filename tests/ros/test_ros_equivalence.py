"""No train/deploy skew, end to end: an episode run by the three ROS nodes (lockstep, over
DDS) is the episode the Gymnasium-side core runs in-process with the same policy: same
steps, same outcome, bit-identical metrics."""

from __future__ import annotations

import json
from typing import Any

import pytest
from std_msgs.msg import String
from std_srvs.srv import SetBool

from sango_msgs_py import names
from sango_policy.agents.greedy import greedy_move
from sango_policy.metrics import summarise
from sango_policy.models import shipped_model_path
from sango_policy.observation import ObservationConfig, build_observation, observation_space
from sango_policy.world import SangoWorld, observation_input
from sango_sim.scenarios import get_scenario
from sango_tools.ros_graph import RosGraph, grouping_node, policy_node, sim_node

pytestmark = pytest.mark.ros

SCENARIO, SEED = "env-1", 4


def _in_process(model: Any, obs_cfg: ObservationConfig) -> dict[str, Any]:
    cfg = get_scenario(SCENARIO).config
    world = SangoWorld(cfg, seed=SEED)
    while True:
        inp = observation_input(world.sim, world.groups)
        if model is None:
            move = greedy_move(inp, cfg.lidar.range_m, 0.6)
        else:
            move = int(model.predict(build_observation(inp, obs_cfg, True), deterministic=True)[0])
        info, _ = world.step(move)
        if info.reached_goal or info.timeout:
            return {
                "outcome": world.stats.outcome,
                "steps": world.stats.steps,
                # The graph measures episodes without the training reward.
                "metrics": {
                    k: v for k, v in summarise([world.stats]).items() if k != "total_reward"
                },
            }


def test_ros_episode_equals_in_process_episode() -> None:
    path = shipped_model_path(SCENARIO, True)
    model = None
    policy: dict[str, Any] = {"policy": "greedy"}
    obs_cfg = ObservationConfig()
    if path is not None:
        from sango_policy.agents.ppo import load_model, model_observation_config

        obs_cfg = model_observation_config(path)
        model = load_model(path, observation_space(obs_cfg, True))
        policy = {"policy": "ppo", "scenario": SCENARIO}
    expected = _in_process(model, obs_cfg)
    # Lockstep with a slow fallback pace: every step waits for its command (up to 5 s; with
    # 1 s, a run on a loaded machine took 54 steps instead of 43) and the policy waits for
    # every step's groups (up to 5 s), so nothing falls back to STAY.
    g = RosGraph(
        [
            sim_node(
                scenario=SCENARIO,
                seed=SEED,
                step_on_command=True,
                rate_hz=0.2,
                autostart=False,
                max_episodes=1,
            ),
            grouping_node(),
            policy_node(groups_timeout_s=5.0, input_timeout_s=30.0, **policy),
        ]
    )
    records: list[dict[str, Any]] = []
    try:
        g.start()
        g.wait_connected(90)
        with g.subscription(String, names.EPISODE, lambda m: records.append(json.loads(m.data))):
            g.call(SetBool, f"/{names.SIM_NODE}/pause", SetBool.Request(data=False))
            g.wait_for(lambda: records, 300, "the episode")
    finally:
        g.stop()
    got = records[0]
    assert got["seed"] == SEED
    assert (got["outcome"], got["steps"]) == (expected["outcome"], expected["steps"])
    assert got["metrics"] == expected["metrics"]
