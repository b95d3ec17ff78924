"""Benchmarks behind ``sango bench sim`` and ``sango bench train`` (they measure, then print)."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator


def bench_sim(
    scenario: str, steps: int = 3000, seed: int = 0, ceiling: bool = False
) -> dict[str, Any]:
    """Simulator steps per second (people + LiDAR + step info), random king moves: without the
    resets between episodes (``steps_per_s``) and with them (``steps_per_s_with_resets``).
    ``ceiling``: also SB3 PPO's rate on the trivial Dict env in the same run, and both rates
    as ratios to it (the machine-independent numbers)."""
    cfg = get_scenario(scenario).config
    sim = Simulator(cfg, seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.integers(9, size=steps)
    for a in actions[:50]:  # warm-up
        sim.step(int(a))
    elapsed = reset_s = 0.0
    done = 0
    while done < steps:
        t0 = time.perf_counter()
        n = 0
        while done + n < steps:
            info = sim.step(int(actions[done + n]))
            n += 1
            if info.reached_goal or info.timeout:
                break
        t1 = time.perf_counter()
        elapsed += t1 - t0
        done += n
        sim.reset()
        reset_s += time.perf_counter() - t1
    out: dict[str, Any] = {
        "scenario": scenario,
        "dynamic": cfg.people.n_dynamic,
        "steps_per_s": round(steps / elapsed, 1),
        "steps_per_s_with_resets": round(steps / (elapsed + reset_s), 1),
    }
    if ceiling:
        from sango_policy.observation import ObservationConfig, observation_space
        from sango_policy.training import TrainConfig

        space = observation_space(ObservationConfig(), True)
        learner = _Learner(lambda: _TrivialDictEnv(space), TrainConfig().n_envs, 1)
        try:
            c = learner.fps(4096)
        finally:
            learner.close()
        out["ceiling_fps"] = round(c, 1)
        out["ratio"] = round(steps / elapsed / c, 3)
        out["ratio_with_resets"] = round(steps / (elapsed + reset_s) / c, 3)
    return out


def bench_sim_scaling(sizes: tuple[int, ...] = (10, 30, 100, 300, 1000)) -> list[dict[str, Any]]:
    """Step cost as the crowd grows, in a COG hall sized so density stays walkable."""
    rows = []
    base = get_scenario("cog-complex").config
    for n in sizes:
        side = max(25.0, float(np.sqrt(n / 0.08)))
        cfg = replace(
            base,
            world=replace(base.world, width_m=side, height_m=side),
            people=replace(base.people, n_dynamic=n),
            agent=replace(base.agent, min_start_goal_m=min(12.0, side / 2)),
        )
        sim = Simulator(cfg, seed=0)
        steps = 300 if n <= 300 else 60
        t0 = time.perf_counter()
        for k in range(steps):
            info = sim.step(k % 9)
            if info.reached_goal or info.timeout:
                sim.reset()
        dt = time.perf_counter() - t0
        rows.append(
            {"dynamic": n, "hall_m": round(side, 1), "step_us": round(1e6 * dt / steps, 1)}
        )
    return rows


class _TrivialDictEnv(gym.Env):  # type: ignore[type-arg]
    """Same spaces as the SANGO env, no work: the SB3 ceiling on this machine."""

    def __init__(self, space: gym.spaces.Dict) -> None:
        self.observation_space = space
        self.action_space = gym.spaces.Discrete(9)
        self._obs = {k: np.zeros(s.shape or (), dtype=np.float32) for k, s in space.spaces.items()}
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self._t = 0
        return self._obs, {}

    def step(self, action: Any) -> Any:
        self._t += 1
        return self._obs, 0.0, False, self._t >= 200, {}


class _Learner:
    """An SB3 PPO with training's settings over ``n_envs`` envs, warmed up by one update;
    :meth:`fps` times further learning on it."""

    def __init__(
        self,
        make_env: Any,
        n_envs: int,
        env_processes: int,
        weights_from: Any = None,
        shard: Any = None,
        local: int | None = None,
    ) -> None:
        """``weights_from``: a loaded PPO whose policy weights the learner starts from (so its
        episodes are a trained agent's, as in training after the warm start); ``shard``: the
        VecEnv of one process's envs (default SB3's DummyVecEnv; training's is SangoVecEnv);
        ``local``: the envs in the learner's process (default an even split)."""
        from sango_policy.training import TrainConfig, make_ppo
        from sango_policy.vec_env import sharded_vec_env

        c = TrainConfig()
        self.venv = sharded_vec_env([make_env for _ in range(n_envs)], env_processes, shard, local)
        try:
            self.model = make_ppo(self.venv, c, seed=0)
            if weights_from is not None:
                self.model.policy.load_state_dict(weights_from.policy.state_dict())
            self.model.learn(total_timesteps=c.n_steps * n_envs)  # warm-up update
        except BaseException:
            self.venv.close()
            raise

    def fps(self, steps: int) -> float:
        start = self.model.num_timesteps
        t0 = time.perf_counter()
        self.model.learn(total_timesteps=steps, reset_num_timesteps=False)
        return float(self.model.num_timesteps - start) / (time.perf_counter() - t0)

    def close(self) -> None:
        self.venv.close()


def _env_fps(make_env: Any, steps: int, n_envs: int, driver: Any = None) -> dict[str, float]:
    """The envs alone in one process, no learner: ``n_envs`` envs stepped together as training
    steps one process's envs (:class:`~sango_policy.vec_env.SangoVecEnv`). Env steps/s counting
    resets (the bound PPO on top cannot pass), the share of that time spent starting episodes,
    and the mean episode length. Actions are uniform random, or ``driver``'s (a loaded PPO,
    deterministic; its inference time is not counted)."""
    from sango_policy.vec_env import SangoVecEnv

    venv = SangoVecEnv([make_env for _ in range(n_envs)])
    reset_s = 0.0

    def timed(begin: Any) -> Any:
        def wrapper(*a: Any, **k: Any) -> Any:
            nonlocal reset_s
            t0 = time.perf_counter()
            try:
                return begin(*a, **k)
            finally:
                reset_s += time.perf_counter() - t0

        return wrapper

    for env in venv.envs:
        env.begin = timed(env.begin)
    venv.seed(0)
    obs = venv.reset()
    reset_s = 0.0
    rng = np.random.default_rng(0)
    env_s = 0.0
    episodes = done = 0
    while done < steps:
        a = driver.predict(obs, deterministic=True)[0] if driver else rng.integers(9, size=n_envs)
        t0 = time.perf_counter()
        obs, _, dones, _ = venv.step(a)
        env_s += time.perf_counter() - t0
        episodes += int(dones.sum())
        done += n_envs
    venv.close()
    return {
        "env_only_fps": done / env_s,
        "reset_share": reset_s / env_s,
        "mean_episode_steps": done / max(1, episodes),
    }


def bench_train(
    scenario: str,
    steps: int = 4096,
    env_processes: int | None = None,
    rounds: int = 3,
    policy: str | None = None,
    learner_envs: int | None = None,
) -> dict[str, Any]:
    """End-to-end PPO env steps/s on the scenario(s) and on the trivial env (the ceiling); also
    training's envs alone in one process (``env_only_fps``), with the share of their time in
    resets.

    ``scenario`` may be a comma-separated training mix (``env-1,env-2,env-3``). With
    ``policy`` (a model zip) the workload is training's: the envs build the model's
    observation (its recorded ObservationConfig, grouping from its space) under the social
    objective (contact ends an episode), the learner starts from the model's weights and the
    env-alone run is driven by it, so episode lengths and resets are a trained agent's.
    Without it, the paper's reward and a fresh learner (near-random actions, long episodes).

    The two learners are built once and timed in ``rounds`` interleaved rounds of ``steps``
    steps each (the order alternates), so a slow spell of this shared machine hits both:
    ``ratio`` is the median of the rounds' ratios, the rates are medians, and ``rounds`` lists
    every round. The scenario's envs are stepped by ``env_processes`` processes,
    ``learner_envs`` of them in the learner's (defaults: training's); the trivial env always
    runs in the learner's process, SB3's fastest case, so the ratio is not flattered by pipe
    overhead on the ceiling."""
    from sango_policy.env import SangoEnv
    from sango_policy.observation import ObservationConfig, observation_space
    from sango_policy.reward import RewardConfig, reward_preset
    from sango_policy.training import TrainConfig

    if rounds < 1 or steps < 1:
        raise ValueError(f"bench train: rounds and steps must be >= 1, got {rounds} and {steps}")
    cfg = TrainConfig()
    if env_processes is not None or learner_envs is not None:
        cfg = replace(
            cfg,
            env_processes=cfg.env_processes if env_processes is None else env_processes,
            learner_envs=cfg.learner_envs if learner_envs is None else learner_envs,
        )
    names = tuple(n for n in scenario.split(",") if n)
    for n in names:
        get_scenario(n)
    model: Any = None
    obs_cfg, grouping, reward = ObservationConfig(), True, RewardConfig()
    if policy is not None:
        from sango_policy.agents.ppo import load_ppo, model_observation_config

        model = load_ppo(policy)
        obs_cfg = model_observation_config(policy)
        grouping = "groups" in model.observation_space.spaces
        reward = reward_preset("social")

    def make_env() -> Any:
        return SangoEnv(
            scenario=names[0],
            scenarios=names,
            grouping=grouping,
            reward=reward,
            observation=obs_cfg,
        )

    space = observation_space(obs_cfg, grouping)
    from sango_policy.vec_env import SangoVecEnv

    train = _Learner(
        make_env,
        cfg.n_envs,
        cfg.env_processes,
        weights_from=model,
        shard=SangoVecEnv,
        local=cfg.local_envs() if cfg.env_processes > 1 else None,
    )
    local_envs = getattr(train.venv, "local_envs", cfg.n_envs)
    try:
        ceiling = _Learner(lambda: _TrivialDictEnv(space), cfg.n_envs, 1)
        try:
            per_round = []
            for r in range(rounds):
                if r % 2 == 0:
                    t, c = train.fps(steps), ceiling.fps(steps)
                else:
                    c, t = ceiling.fps(steps), train.fps(steps)
                per_round.append({"train_fps": t, "ceiling_fps": c, "ratio": t / c})
        finally:
            ceiling.close()
    finally:
        train.close()
    env_only = _env_fps(make_env, steps, cfg.n_envs, model)

    def median(key: str) -> float:
        return float(np.median([x[key] for x in per_round]))

    return {
        "scenario": scenario,
        "policy": Path(policy).name if policy else None,
        "train_fps": round(median("train_fps"), 1),
        "ceiling_fps": round(median("ceiling_fps"), 1),
        "ratio": round(median("ratio"), 3),
        "env_only_fps": round(env_only["env_only_fps"], 1),
        "reset_share": round(env_only["reset_share"], 3),
        "mean_episode_steps": round(env_only["mean_episode_steps"], 1),
        "env_processes": cfg.env_processes,
        "learner_envs": local_envs,
        "rounds": [
            {k: round(v, 3 if k == "ratio" else 1) for k, v in x.items()} for x in per_round
        ],
    }
