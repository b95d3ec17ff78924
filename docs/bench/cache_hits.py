"""Cache hit rates and Dijkstra counts on training's real workload (one SangoEnv on the shipped
mix, driven by the shipped model).

Usage: .venv/bin/python docs/bench/cache_hits.py STEPS   (output: docs/bench/cache-hits.txt)
"""

import sys
from collections import Counter
from pathlib import Path

import torch

from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv
from sango_policy.reward import reward_preset
from sango_sim import kernels
from sango_sim.pedestrians import crowd as crowd_mod
from sango_sim.planning import plan_grid as plan_mod
from sango_sim.sensors import lidar as lidar_mod

torch.set_num_threads(1)

cnt = Counter()
phase = ["reset"]
orig_ff = kernels.flow_field


def ff(*a):
    cnt[f"dijkstra {phase[0]}"] += 1
    return orig_ff(*a)


kernels.flow_field = ff
orig_gr = kernels.grid_ranges


def gr(*a):
    cnt["lidar miss"] += 1
    return orig_gr(*a)


kernels.grid_ranges = gr
orig_scan = lidar_mod.Lidar.grid_ranges


def scan(self, o):
    cnt["lidar calls"] += 1
    return orig_scan(self, o)


lidar_mod.Lidar.grid_ranges = scan
orig_fn = plan_mod.PlanGrid.flow_next


def fn(self, dest):
    cnt["clean calls"] += 1
    cnt["clean hits"] += (int(dest[0]), int(dest[1])) in self._fields
    return orig_fn(self, dest)


plan_mod.PlanGrid.flow_next = fn
orig_nn = crowd_mod.Crowd._need_noisy


def nn(self, k):
    cnt["noisy built"] += not self._noisy_built[k]
    return orig_nn(self, k)


crowd_mod.Crowd._need_noisy = nn
path = str(
    Path(__file__).resolve().parents[2]
    / "sango_policy/sango_policy/models/mosang-eval-grouping.zip"
)
env = SangoEnv(
    scenario="env-1",
    scenarios=("env-1", "env-2", "env-3"),
    grouping=True,
    reward=reward_preset("social"),
    observation=model_observation_config(path),
)
model = load_ppo(path)
steps = int(sys.argv[1])
cnt.clear()
obs, info = env.reset(seed=0)
resets = 1
phase[0] = "step"
for k in range(steps):
    a, _ = model.predict(obs, deterministic=True)
    obs, r, term, trunc, info = env.step(int(a))
    if term or trunc:
        phase[0] = "reset"
        obs, info = env.reset(seed=k + 1)
        resets += 1
        phase[0] = "step"
print(f"{steps} steps, {resets} resets")
for k, v in sorted(cnt.items()):
    print(f"  {k}: {v}  ({v / resets:.2f} per reset)")
print(f"  clean-field hit rate {cnt['clean hits'] / cnt['clean calls']:.1%}")
print(f"  lidar hit rate {1 - cnt['lidar miss'] / cnt['lidar calls']:.1%}")
print(f"  noisy fields built per reset {cnt['noisy built'] / resets:.2f} of 8")
