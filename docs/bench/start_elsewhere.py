"""Training's real workload with the learner's episode starts made by the helper (the tenth
session's change, `sango_policy.vec_env.START_ELSEWHERE`) and without, in one run.

Usage: .venv/bin/python docs/bench/start_elsewhere.py [ROUNDS] [STEPS]

Builds `sango bench train`'s learner on the real workload (the shipped model's weights and
observation, the social objective, 4 envs in 2 processes) ROUNDS times each way (default 6),
alternating which way goes first from round to round, and times `learn` for STEPS steps
(default 8192). In the learner's process it also times every reset of its own envs, by kind:
one whose simulator the helper sent ("sent"), one drawn for the helper whose simulator was not
there in time ("not there", started inline), one started ahead here ("ahead") and one started
inline ("inline"). Prints each round and the median of the rounds' with/without ratios. The
episodes are the same either way (tests/policy/test_policy_batched_env.py).
"""

from __future__ import annotations

import statistics
import sys
import time
from collections import Counter
from typing import Any

import torch

import sango_policy.vec_env as vec_env
from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv, StartElsewhere
from sango_policy.reward import reward_preset
from sango_policy.vec_env import SangoVecEnv
from sango_tools.benchmarks import _Learner

SHIPPED = "sango_policy/sango_policy/models/mosang-eval-grouping.zip"
MIX = ("env-1", "env-2", "env-3")


def _kind(env: SangoEnv) -> str:
    head = env._prepared[0] if env._prepared else None
    if isinstance(head, StartElsewhere):
        return "sent" if head.payload is not None else "not there"
    return "inline" if head is None else "ahead"


def one(on: bool, model: Any, steps: int) -> tuple[float, Counter[str]]:
    vec_env.START_ELSEWHERE = on
    obs = model_observation_config(SHIPPED)

    def make() -> SangoEnv:
        return SangoEnv(scenarios=MIX, reward=reward_preset("social"), observation=obs)

    learner = _Learner(make, 4, 2, weights_from=model, shard=SangoVecEnv)
    times: Counter[str] = Counter()
    try:
        for env in learner.venv._local.envs:

            def timed(*a: Any, _begin: Any = env.begin, _env: SangoEnv = env, **k: Any) -> Any:
                kind = _kind(_env)
                t0 = time.perf_counter()
                try:
                    return _begin(*a, **k)
                finally:
                    times[f"{kind} s"] += time.perf_counter() - t0
                    times[f"{kind} n"] += 1

            env.begin = timed  # type: ignore[method-assign]
        return learner.fps(steps), times
    finally:
        learner.close()


def main() -> int:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 6
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 8192
    torch.set_num_threads(1)
    model = load_ppo(SHIPPED)
    fps: dict[bool, list[float]] = {True: [], False: []}
    for r in range(rounds):
        for on in (True, False) if r % 2 == 0 else (False, True):
            rate, times = one(on, model, steps)
            fps[on].append(rate)
            parts = ", ".join(
                f"{kind} {times[kind + ' n']} in {times[kind + ' s']:.3f} s"
                for kind in ("sent", "not there", "ahead", "inline")
                if times[kind + " n"]
            )
            print(f"round {r + 1} {'with   ' if on else 'without'} {rate:7.1f} steps/s; "
                  f"the learner's resets: {parts}")  # fmt: skip
    ratios = [a / b for a, b in zip(fps[True], fps[False], strict=True)]
    print(
        f"median steps/s with {statistics.median(fps[True]):.1f}, without "
        f"{statistics.median(fps[False]):.1f}; median of the rounds' ratios "
        f"{statistics.median(ratios):.3f} ({', '.join(f'{x:.3f}' for x in ratios)})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
