"""The Gymnasium bridge: checkers, spaces, determinism, reward terms in info."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sango_policy  # noqa: F401  (registers the ids)
from sango_policy.env import SangoEnv


@pytest.mark.parametrize(
    "env_id,scenario,grouping",
    [
        ("sango/COG-v0", "cog-simple", True),
        ("sango/MOSANG-v0", "env-1", False),
    ],
)
def test_checkers_pass_without_warnings(env_id, scenario, grouping) -> None:
    env = gym.make(env_id, scenario=scenario, grouping=grouping).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)
    assert ("groups" in env.observation_space.spaces) == grouping


def test_default_scenarios_and_registration() -> None:
    assert gym.make("sango/COG-v0").unwrapped.scenario_names == ("cog-complex",)
    assert gym.make("sango/MOSANG-v0").unwrapped.scenario_names == ("mosang-complex",)


def test_same_seed_identical_rollout() -> None:
    def roll(seed: int) -> list:
        env = SangoEnv(scenario="cog-simple")
        obs, _ = env.reset(seed=seed)
        out = [np.concatenate([v for v in obs.values()])]
        rng = np.random.default_rng(0)
        for _ in range(40):
            obs, r, te, tr, _info = env.step(int(rng.integers(9)))
            out.append(np.concatenate([*obs.values(), [r]]))
            if te or tr:
                break
        return out

    a, b, c = roll(5), roll(5), roll(6)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_reward_terms_reported_and_sum_to_reward() -> None:
    env = SangoEnv(scenario="cog-medium")
    env.reset(seed=1)
    for a in range(9):
        obs, r, _te, _tr, info = env.step(a)
        terms = info["reward_terms"]
        assert set(terms) >= {
            "collision_person",
            "collision_core",
            "person_proximity",
            "group_proximity",
            "progress",
            "goal",
            "timeout",
            "step",
        }
        assert sum(terms.values()) == pytest.approx(r)
        assert terms["step"] == -1.0
        assert all(env.observation_space[k].contains(v) for k, v in obs.items())


def test_truncated_at_horizon_terminated_at_goal() -> None:
    env = SangoEnv(scenario="cog-simple")
    env.reset(seed=0)
    w = env.world
    tau = w.sim.config.tau
    for t in range(tau):
        _, _, te, tr, info = env.step(8)
        if t < tau - 1:
            assert not tr
    assert tr and not te and "episode_metrics" in info
    env.reset(seed=0)
    env.world.sim.agent_xy = env.world.sim.goal_xy + np.array([0.0, 1.0])
    _, r, te, tr, _ = env.step(1)  # down onto the goal
    assert te and not tr and r > 2000


@pytest.mark.parametrize("scenario", ["env-2", "env-3"])
def test_waypoint_alone_leads_to_the_goal(scenario) -> None:
    """Following only obs["waypoint"] through rooms and corridors reaches the goal: the static
    path keeps clearance, so the king-move lattice never gets stuck on a corner."""
    from sango_sim.actions import action_towards

    env = SangoEnv(scenario=scenario)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for _ in range(env.world.sim.config.tau):
            wp = obs["waypoint"]
            obs, _, te, tr, _ = env.step(action_towards(float(wp[0]), float(wp[1])))
            if te or tr:
                break
        assert te, (scenario, seed)


def test_contact_ends_a_training_episode_only_under_contact_ends() -> None:
    """Under the social preset the first contact is `terminated`; under the paper's reward
    the same episode goes on (evaluation's protocol)."""
    from sango_policy.reward import reward_preset

    def first_contact(reward) -> tuple[int, bool, bool]:
        env = SangoEnv(scenario="cog-complex", reward=reward)
        env.reset(seed=3)
        for t in range(env.world.sim.config.tau):
            _, _, term, trunc, info = env.step(8)  # stand still: people walk into the robot
            if info["collision"] == "dynamic" or term or trunc:
                return t, term, trunc
        raise AssertionError("no contact in the episode")

    t_social, term_social, _ = first_contact(reward_preset("social"))
    t_paper, term_paper, trunc_paper = first_contact(reward_preset("paper"))
    assert t_social == t_paper  # the same step: the reward does not change the world
    assert term_social and not term_paper and not trunc_paper


def test_people_velocities_are_relative_to_the_robot() -> None:
    from sango_policy.observation import ObservationConfig, build_observation
    from sango_policy.world import observation_input

    env = SangoEnv(scenario="cog-complex")
    env.reset(seed=1)
    env.step(3)  # one move right: the robot has a velocity now
    inp = observation_input(env.world.sim, env.world.groups)
    assert np.hypot(*inp.agent_vel) > 0
    rel = build_observation(inp, ObservationConfig(), True)
    world = build_observation(inp, ObservationConfig(relative_velocity=False), True)
    speed = ObservationConfig().max_speed_mps
    present = rel["people"].reshape(-1, 6)[:, 5] > 0
    assert present.any() and "motion" in rel and "motion" not in world
    delta = (world["people"].reshape(-1, 6) - rel["people"].reshape(-1, 6))[present, 3:5]
    expected = np.clip(inp.agent_vel / speed, -1, 1).astype(np.float32)
    np.testing.assert_allclose(delta, np.broadcast_to(expected, delta.shape), atol=1e-6)
    np.testing.assert_allclose(rel["motion"], expected)


def test_a_step_after_the_episode_ended_is_refused_until_a_reset() -> None:
    """After a timeout the env went on stepping, with another timeout penalty each step."""
    env = SangoEnv(scenario="cog-simple", sim_overrides={"tau": 5})
    env.reset(seed=0)
    for _ in range(5):
        *_, terminated, truncated, _ = env.step(8)  # STAY: the episode times out
    assert truncated and not terminated
    with pytest.raises(gym.error.ResetNeeded, match="call reset"):
        env.step(8)
    env.reset(seed=1)
    env.step(8)  # a new episode steps


def test_a_fractional_action_is_refused_not_truncated() -> None:
    """step(2.7) was taken as move 2 (int() truncates); integers of any type still step."""
    env = SangoEnv(scenario="cog-simple")
    env.reset(seed=0)
    for bad in (2.7, -0.5, 9):
        with pytest.raises(ValueError, match=r"action must be an int in 0\.\.8"):
            env.step(bad)
    env.step(np.int64(3))
    env.step(np.array(4))
    env.step(5.0)  # an integral float is that move
