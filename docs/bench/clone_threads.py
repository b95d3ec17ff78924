"""Behaviour cloning with torch on one thread and on two, from the same model and pairs.

Usage: .venv/bin/python docs/bench/clone_threads.py
Collects the default run's 30,000 demonstration pairs (seed 0, two processes), then clones a
fresh model (training seed 0) six times, alternating one and two torch threads, and prints
each run's seconds, accuracy and a hash of the cloned weights. Cloning is the warm start's one
serial phase (the helper process idles beside it), so a second thread is the one free core
it could use.
"""

import hashlib
import time

import torch

from sango_policy.agents.ppo import configure_torch
from sango_policy.observation import ObservationConfig
from sango_policy.pretrain import behaviour_clone, collect_demos
from sango_policy.reward import reward_preset
from sango_policy.training import TrainConfig, make_ppo, make_vec_env

configure_torch()
cfg = TrainConfig()
obs, act = collect_demos(("env-1", "env-2", "env-3"), True, 30000, 0, processes=2)
venv = make_vec_env(
    ("env-1", "env-2", "env-3"),
    True,
    cfg.n_envs,
    0,
    reward_preset(cfg.reward_preset),
    None,
    env_processes=1,
    observation=ObservationConfig(),
)
for th in (1, 2) * 3:
    model = make_ppo(venv, cfg, 0)
    torch.set_num_threads(th)  # after make_ppo: its configure_torch() sets one thread
    t = time.perf_counter()
    acc = behaviour_clone(model, obs, act, epochs=cfg.bc_epochs, seed=0)
    dt = time.perf_counter() - t
    h = hashlib.sha256(
        b"".join(p.detach().numpy().tobytes() for p in model.policy.parameters())
    ).hexdigest()[:16]
    print(th, "threads", round(dt, 2), "s", acc, h, flush=True)
