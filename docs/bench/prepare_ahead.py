"""Episodes started ahead by the helper process: on against off, PPO steps/s on training's real
workload (learner from the shipped model's weights, 2 processes), interleaved rounds.

Usage: .venv/bin/python docs/bench/prepare_ahead.py   (output: docs/bench/prepare-ahead.txt)
"""

import time

import numpy as np
import torch

from sango_policy import vec_env
from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv
from sango_policy.reward import reward_preset
from sango_policy.training import TrainConfig, make_ppo

torch.set_num_threads(1)

pol = "sango_policy/sango_policy/models/mosang-eval-grouping.zip"
model = load_ppo(pol)
oc = model_observation_config(pol)


def mk() -> SangoEnv:
    return SangoEnv(
        scenario="env-1",
        scenarios=("env-1", "env-2", "env-3"),
        reward=reward_preset("social"),
        observation=oc,
    )


L = {}
for name, ahead in (("prefetch off", 0), ("prefetch on", 4)):
    vec_env.PREPARE_AHEAD = ahead
    v = vec_env.ShardedVecEnv([mk] * 4, 2, vec_env.SangoVecEnv)
    m = make_ppo(v, TrainConfig(), 0)
    m.policy.load_state_dict(model.policy.state_dict())
    m.learn(1024)
    L[name] = m
res = {k: [] for k in L}
for r in range(6):
    for name in list(L) if r % 2 == 0 else list(L)[::-1]:
        m = L[name]
        s = m.num_timesteps
        t = time.perf_counter()
        m.learn(4096, reset_num_timesteps=False)
        res[name].append((m.num_timesteps - s) / (time.perf_counter() - t))
for k, v in res.items():
    print(k, [round(x) for x in v], "median", round(float(np.median(v))))
for m in L.values():
    m.env.close()
