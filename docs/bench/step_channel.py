"""The helper's step through the shared channel against through the pipe, on training's
real workload.

Usage: .venv/bin/python docs/bench/step_channel.py [STEPS] [ROUNDS]
(output: docs/bench/step-channel.txt)

Three learners as `sango bench train --policy <shipped model>` builds them: training's with
its helper stepping through the shared channel (``vec_env.SHARED_STEPS``, the default on x86),
the same through the pipe (the channel switched off before the helper is forked), and the
ceiling (SB3 PPO on the trivial env with the same spaces). Each learns STEPS steps in ROUNDS
rounds, the order rotating each round. Prints per round the env steps per second, the ratio
to the ceiling, and the microseconds per vector step the learner spends on its own shard and
then waiting for the helper's reply.
"""

from __future__ import annotations

import sys
import time
from collections import defaultdict
from typing import Any

import numpy as np

from sango_policy import vec_env
from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv
from sango_policy.observation import observation_space
from sango_policy.reward import reward_preset
from sango_tools.benchmarks import _Learner, _TrivialDictEnv

MODEL = "sango_policy/sango_policy/models/mosang-eval-grouping.zip"
MIX = ("env-1", "env-2", "env-3")
spent: dict[str, float] = defaultdict(float)


def _timed(owner: Any, name: str, label: str) -> None:
    f = getattr(owner, name)

    def wrapper(*a: Any, **k: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            spent[label] += time.perf_counter() - t0

    setattr(owner, name, wrapper)


def main() -> None:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 8192
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    model = load_ppo(MODEL)
    obs_cfg = model_observation_config(MODEL)
    kw = {"observation": obs_cfg, "grouping": True, "reward": reward_preset("social")}

    def make_env() -> SangoEnv:
        return SangoEnv(scenario=MIX[0], scenarios=MIX, **kw)

    learners: dict[str, Any] = {}
    for name, shared in (("channel", True), ("pipe", False)):
        vec_env.SHARED_STEPS = shared  # read when the helper is forked
        learners[name] = _Learner(make_env, 4, 2, weights_from=model, shard=vec_env.SangoVecEnv)
        on = learners[name].venv._channels[0] is not None
        assert on == shared, f"{name}: channel {'on' if on else 'off'}"
    vec_env.SHARED_STEPS = True
    learners["ceiling"] = _Learner(lambda: _TrivialDictEnv(observation_space(obs_cfg, True)), 4, 1)
    # Timers after the helpers are forked: they count the learner's process only.
    _timed(vec_env, "_handle", "shard")
    _timed(vec_env.ShardedVecEnv, "_reply", "wait")
    _timed(vec_env._StepChannel, "reply", "wait")
    order = list(learners)
    rows: dict[str, list[tuple[float, float, float]]] = {k: [] for k in order}
    try:
        for r in range(rounds):
            for name in order[r % 3 :] + order[: r % 3]:
                spent.clear()
                fps = learners[name].fps(steps)
                v = steps / 4
                rows[name].append((fps, spent["shard"] / v * 1e6, spent["wait"] / v * 1e6))
    finally:
        for lr in learners.values():
            lr.close()
    print(f"{', '.join(MIX)}, 4 envs in 2 processes, {steps} steps a round, {rounds} rounds")
    print("round: learner, env steps/s, ratio to the ceiling, us per vector step on the")
    print("learner's own shard, then waiting for the helper")
    for r in range(rounds):
        ceiling = rows["ceiling"][r][0]
        for name in ("channel", "pipe"):
            fps, shard, wait = rows[name][r]
            print(
                f"  {r + 1}: {name:8s} {fps:7.1f}  {fps / ceiling:.3f}  {shard:6.1f}  {wait:6.1f}"
            )
        print(f"  {r + 1}: ceiling  {ceiling:7.1f}")
    for name in ("channel", "pipe"):
        ratios = [rows[name][r][0] / rows["ceiling"][r][0] for r in range(rounds)]
        waits = [rows[name][r][2] for r in range(rounds)]
        print(
            f"median {name:8s} ratio {np.median(ratios):.3f}, "
            f"wait {np.median(waits):.1f} us per vector step"
        )


if __name__ == "__main__":
    main()
