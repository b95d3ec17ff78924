"""Hashes of every observation, reward, done and info of fixed 4-env SangoVecEnv runs.

Usage: .venv/bin/python docs/bench/trace_hashes.py [STEPS]   (default 1000)

Five runs: the env-1..3 mix driven by the shipped model (its observation, the social reward),
random moves on the mix with and without grouping, cog-complex and cog-simple. Run it at two
commits (e.g. a `git archive` export with PYTHONPATH pointing at its five source roots and its
own NUMBA_CACHE_DIR) and compare the lines: equal hashes mean the same episodes bit for bit.
"""

from __future__ import annotations

import hashlib
import os
import sys
from typing import Any

import numpy as np
import torch

import sango_policy
from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv
from sango_policy.reward import reward_preset
from sango_policy.vec_env import SangoVecEnv

MODEL = os.path.join(os.path.dirname(sango_policy.__file__), "models", "mosang-eval-grouping.zip")
MIX = ("env-1", "env-2", "env-3")


def feed(
    h: Any, obs: dict[str, np.ndarray], r: Any = None, d: Any = None, infos: Any = None
) -> None:
    for k in sorted(obs):
        h.update(k.encode())
        h.update(np.ascontiguousarray(obs[k]).tobytes())
    if r is None:
        return
    h.update(np.asarray(r).tobytes())
    h.update(np.asarray(d).tobytes())
    for info in infos:
        for k in sorted(info):
            v = info[k]
            if k == "terminal_observation":
                feed(h, v)
            elif k == "episode":  # its "t" is wall-clock time
                h.update(repr((v["r"], v["l"])).encode())
            else:
                h.update(repr((k, v)).encode())


def run(names: tuple[str, ...], kw: dict[str, Any], model: Any, seed: int, n: int) -> str:
    venv = SangoVecEnv(
        [lambda: SangoEnv(scenario=names[0], scenarios=names, **kw) for _ in range(4)]
    )
    venv.seed(seed)
    obs = venv.reset()
    h = hashlib.sha256()
    feed(h, obs)
    rng = np.random.default_rng(seed)
    for _ in range(n):
        a = model.predict(obs, deterministic=True)[0] if model else rng.integers(9, size=4)
        obs, r, d, infos = venv.step(a)
        feed(h, obs, r, d, infos)
    venv.close()
    return h.hexdigest()[:16]


def main() -> int:
    torch.set_num_threads(1)
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    model = load_ppo(MODEL)
    shipped = {
        "observation": model_observation_config(MODEL),
        "grouping": True,
        "reward": reward_preset("social"),
    }
    print("mix shipped   ", run(MIX, shipped, model, 0, steps), flush=True)
    print("mix random    ", run(MIX, {"grouping": True}, None, 1, steps), flush=True)
    print("mix nogroup   ", run(MIX, {"grouping": False}, None, 2, steps // 2), flush=True)
    print("cog-complex   ", run(("cog-complex",), {"grouping": True}, None, 3, steps), flush=True)
    print(
        "cog-simple    ", run(("cog-simple",), {"grouping": True}, None, 4, steps // 2), flush=True
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
