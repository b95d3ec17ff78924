"""How the helper steps, on training's real workload: through the pipe, through the shared
channel, and through the channel with the people of the next step moved ahead (by the helper
while the learner runs the policy, by the learner while it waits for the helper: today's
default on x86).

Usage: .venv/bin/python docs/bench/step_channel.py [STEPS] [ROUNDS]
(output: docs/bench/step-channel.txt)

Four learners as `sango bench train --policy <shipped model>` builds them: training's three
ways (``vec_env.SHARED_STEPS`` and ``vec_env.STEP_AHEAD`` set before its helper is forked,
and while it learns: pipe = neither, channel = the first, channel + ahead = both; two envs
in each process) and the ceiling (SB3 PPO on the trivial env with the same spaces). Each
learns STEPS steps in ROUNDS rounds, the order rotating each round. Prints per round the env
steps per second, the ratio to the ceiling, and the microseconds per vector step the learner
spends on its own shard and then in the helper's reply (the work it does meanwhile, people
moved ahead and episodes started ahead, is in neither: timers.py); then the medians.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from timers import Timers

from sango_policy import vec_env
from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv
from sango_policy.observation import observation_space
from sango_policy.reward import reward_preset
from sango_tools.benchmarks import _Learner, _TrivialDictEnv

MODEL = "sango_policy/sango_policy/models/mosang-eval-grouping.zip"
MIX = ("env-1", "env-2", "env-3")
VARIANTS = {  # shared channel, people moved ahead, envs in the learner's process
    "pipe": (False, False, 2),
    "channel": (True, False, 2),
    "channel + ahead": (True, True, 2),
}
timers = Timers()
spent = timers.spent


def main() -> None:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 8192
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    model = load_ppo(MODEL)
    obs_cfg = model_observation_config(MODEL)
    kw = {"observation": obs_cfg, "grouping": True, "reward": reward_preset("social")}

    def make_env() -> SangoEnv:
        return SangoEnv(scenario=MIX[0], scenarios=MIX, **kw)

    learners: dict[str, Any] = {}
    for name, (shared, ahead, local) in VARIANTS.items():
        vec_env.SHARED_STEPS, vec_env.STEP_AHEAD = shared, ahead  # the helper reads them now
        learners[name] = _Learner(
            make_env, 4, 2, weights_from=model, shard=vec_env.SangoVecEnv, local=local
        )
        on = learners[name].venv._channels[0] is not None
        assert on == shared, f"{name}: channel {'on' if on else 'off'}"
    vec_env.SHARED_STEPS, vec_env.STEP_AHEAD = True, True
    learners["ceiling"] = _Learner(lambda: _TrivialDictEnv(observation_space(obs_cfg, True)), 4, 1)
    # Timers after the helpers are forked: they count the learner's process only.
    timers.wrap(vec_env, "_handle", "shard")
    timers.wrap(vec_env.ShardedVecEnv, "_reply", "wait")
    timers.wrap(vec_env._StepChannel, "reply", "wait")
    # The learner's work while it waits, inside the reply: in neither row.
    timers.wrap(vec_env.SangoVecEnv, "step_ahead_one", "ahead")
    timers.wrap(vec_env.SangoVecEnv, "prepare_one", "ahead")
    order = list(learners)
    rows: dict[str, list[tuple[float, float, float]]] = {k: [] for k in order}
    try:
        for r in range(rounds):
            for name in order[r % len(order) :] + order[: r % len(order)]:
                timers.clear()
                vec_env.STEP_AHEAD = VARIANTS[name][1] if name in VARIANTS else True
                fps = learners[name].fps(steps)
                v = steps / 4
                rows[name].append((fps, spent["shard"] / v * 1e6, spent["wait"] / v * 1e6))
    finally:
        for lr in learners.values():
            lr.close()
    print(f"{','.join(MIX)}, 4 envs in 2 processes, {steps} steps a round, {rounds} rounds")
    print("round: learner, env steps/s, ratio to the ceiling, us per vector step on the")
    print("learner's own shard, then waiting for the helper")
    for r in range(rounds):
        ceiling = rows["ceiling"][r][0]
        for name in VARIANTS:
            fps, shard, wait = rows[name][r]
            print(
                f"  {r + 1}: {name:15s} {fps:7.1f}  {fps / ceiling:.3f}  {shard:6.1f}  {wait:6.1f}"
            )
        print(f"  {r + 1}: {'ceiling':15s} {ceiling:7.1f}")
    for name in VARIANTS:
        ratios = [rows[name][r][0] / rows["ceiling"][r][0] for r in range(rounds)]
        waits = [rows[name][r][2] for r in range(rounds)]
        print(
            f"median {name:15s} ratio {np.median(ratios):.3f}, "
            f"wait {np.median(waits):.1f} us per vector step"
        )


if __name__ == "__main__":
    main()
