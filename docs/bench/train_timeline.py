"""Where a PPO training step's wall time goes, on training's real workload and on the ceiling.

Usage: .venv/bin/python docs/bench/train_timeline.py [STEPS] [ROUNDS]
(output: docs/bench/train-timeline.txt)

Two learners as `sango bench train` builds them: training's (the env-1..3 mix, 4 envs in 2
processes, the learner starting from the shipped model's weights, so episodes are a trained
agent's) and the ceiling's (SB3 PPO on the trivial env with the same spaces). Each is timed
learning STEPS steps in ROUNDS interleaved rounds, with timers around the policy's forward
pass, the PPO update, the learner's own shard of envs, the wait for the helper's shard and
the work the learner does while it waits: the people it moves a step ahead
(vec_env.SangoVecEnv.step_ahead_one) and its envs' next episodes it starts ahead while the
helper starts one inline (vec_env.SangoVecEnv.prepare_one); the wait itself is the reply's
time without them (timers.py).
Prints microseconds per env step (median over rounds); "other" is the rest of SB3's rollout
loop (buffers, callbacks). A second table times the policy's forward pass on one batch of
observations with the cache warm and with an env step run between calls.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common import policies
from stable_baselines3.common.utils import obs_as_tensor
from timers import Timers

from sango_policy import vec_env
from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv
from sango_policy.reward import reward_preset
from sango_tools.benchmarks import _Learner, _TrivialDictEnv

torch.set_num_threads(1)
MODEL = "sango_policy/sango_policy/models/mosang-eval-grouping.zip"
MIX = ("env-1", "env-2", "env-3")
timers = Timers()
spent = timers.spent


ROWS = (
    "policy forward",
    "PPO update",
    "learner's shard of envs",
    "waiting for the helper",
    "people ahead, while waiting",
    "episodes started ahead, while waiting",
)
timers.wrap(policies.ActorCriticPolicy, "forward", ROWS[0])
timers.wrap(PPO, "train", ROWS[1])
timers.wrap(vec_env, "_handle", ROWS[2])  # in the learner's process: its own shard
timers.wrap(vec_env.ShardedVecEnv, "_reply", ROWS[3])  # a reply through the pipe
timers.wrap(vec_env._StepChannel, "reply", ROWS[3])  # through the shared channel
# The learner's work while it waits (inside the reply, so not counted as waiting):
timers.wrap(vec_env.SangoVecEnv, "step_ahead_one", ROWS[4])
timers.wrap(vec_env.SangoVecEnv, "prepare_one", ROWS[5])


def make_env() -> Any:
    return SangoEnv(
        scenario=MIX[0],
        scenarios=MIX,
        grouping=True,
        reward=reward_preset("social"),
        observation=model_observation_config(MODEL),
    )


def main() -> int:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 8192
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    model = load_ppo(MODEL)
    train = _Learner(make_env, 4, 2, weights_from=model, shard=vec_env.SangoVecEnv)
    ceiling = _Learner(lambda: _TrivialDictEnv(model.observation_space), 4, 1)
    per: dict[str, list[dict[str, float]]] = {"training": [], "ceiling": []}
    try:
        for r in range(rounds):
            order = [("training", train), ("ceiling", ceiling)]
            for name, learner in order if r % 2 == 0 else order[::-1]:
                timers.clear()
                t0 = time.perf_counter()
                learner.fps(steps)
                wall = time.perf_counter() - t0
                row = {k: spent.get(k, 0.0) / steps * 1e6 for k in ROWS}
                row["all of it"] = wall / steps * 1e6
                row["other"] = row["all of it"] - sum(row[k] for k in ROWS)
                per[name].append(row)
    finally:
        ceiling.close()
        train.close()
    print(f"us per env step, median of {rounds} interleaved rounds of {steps} steps")
    print(f"{'':28s}{'training':>10s}{'ceiling':>10s}")
    for k in ("all of it", *ROWS, "other"):
        t, c = (float(np.median([x[k] for x in per[n]])) for n in ("training", "ceiling"))
        print(f"  {k:26s}{t:10.1f}{c:10.1f}")
    ratios = [c["all of it"] / t["all of it"] for t, c in zip(per["training"], per["ceiling"])]
    print(f"  ratio (ceiling time / training time), median: {np.median(ratios):.3f}")
    print("  (the medians of the rows are not each from one round; the rounds:)")
    print("  round: training all of it, its envs' part (shard + wait + the work while waiting),")
    print("  ceiling all of it, ratio")
    for r, (t, c) in enumerate(zip(per["training"], per["ceiling"], strict=True)):
        envs = t[ROWS[2]] + t[ROWS[3]] + t[ROWS[4]] + t[ROWS[5]]
        print(
            f"  {r + 1}: {t['all of it']:.1f}, {envs:.1f}, {c['all of it']:.1f}, "
            f"{c['all of it'] / t['all of it']:.3f}"
        )

    # The forward pass alone, warm and with an env step between calls.
    venv = vec_env.SangoVecEnv([make_env for _ in range(4)])
    venv.seed(0)
    obs = venv.reset()
    for _ in range(50):
        obs = venv.step(model.predict(obs, deterministic=True)[0])[0]
    pol = model.policy

    def forward_us(env_between: bool, n: int = 300) -> float:
        ts = []
        for _ in range(n):
            if env_between:
                venv.step(np.zeros(4, dtype=int))
            x = obs_as_tensor(obs, "cpu")
            t0 = time.perf_counter()
            with torch.no_grad():
                pol(x)
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts)) * 1e6

    warm = [forward_us(False) for _ in range(2)]
    cold = [forward_us(True) for _ in range(2)]
    venv.close()
    print("policy forward on one batch of 4 observations (us, median of 300 calls, 2 runs)")
    print(f"  back to back:             {warm[0]:.0f}, {warm[1]:.0f}")
    print(f"  an env step between calls: {cold[0]:.0f}, {cold[1]:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
