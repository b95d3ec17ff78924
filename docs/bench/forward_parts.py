"""Where one forward call of the shipped policy goes, on one batch of 4 observations.

Usage: .venv/bin/python docs/bench/forward_parts.py [CALLS]
(output: docs/bench/forward-parts.txt)

Times, back to back with warm caches (median of CALLS calls each, microseconds): SB3's whole
``policy(obs)`` as a rollout calls it, the features extractor, the two MLP stacks, the action
and value heads, and the action distribution (torch ``Categorical`` built from the logits, a
sample and its log-probability), which is what a rollout step does after the heads.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np
import torch
from stable_baselines3.common.utils import obs_as_tensor

from sango_policy.agents.ppo import load_ppo

torch.set_num_threads(1)
MODEL = "sango_policy/sango_policy/models/mosang-eval-grouping.zip"


def median_us(f: Callable[[], object], calls: int) -> float:
    for _ in range(50):
        f()
    ts = []
    for _ in range(calls):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)) * 1e6


def main() -> int:
    calls = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    pol = load_ppo(MODEL).policy
    rng = np.random.default_rng(0)
    space = pol.observation_space.spaces
    obs = {k: rng.random((4, *s.shape), dtype=np.float32) for k, s in space.items()}
    x = obs_as_tensor(obs, "cpu")
    with torch.no_grad():
        feat = pol.extract_features(x)
        lat_pi, lat_vf = pol.mlp_extractor(feat)
        logits = pol.action_net(lat_pi)

    def dist() -> None:
        d = pol.action_dist.proba_distribution(action_logits=logits)
        d.log_prob(d.get_actions())

    parts = {
        "whole forward call": lambda: pol(x),
        "features extractor": lambda: pol.extract_features(x),
        "MLP stacks (policy and value)": lambda: pol.mlp_extractor(feat),
        "action and value heads": lambda: (pol.action_net(lat_pi), pol.value_net(lat_vf)),
        "distribution, sample, log-prob": dist,
    }
    print(f"us per call on a batch of 4 observations, median of {calls} calls, warm caches")
    with torch.no_grad():
        for name, f in parts.items():
            print(f"  {name:32s}{median_us(f, calls):8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
