"""Training's real workload with the learner's episode starts moved into a thread during PPO's
update, against training as it is (tried in the eighth session, not kept).

Usage: .venv/bin/python docs/bench/prepare_in_thread.py [ROUNDS] [STEPS]

Builds `sango bench train`'s learner on the real workload (the shipped model's weights and
observation, the social objective, 4 envs in 2 processes) and times `learn` for STEPS steps
(default 4096) in ROUNDS alternating rounds (default 10): without a callback, and with one
that, from SB3's rollout end to the next rollout's start, starts the learner's own envs' next
episodes ahead in a thread (`SangoVecEnv.prepare_one`). Prints each side's rates, the episodes
the thread started, and the median of the rounds' with/without ratios. The episodes are the
same either way (a start ahead draws what the reset would).
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv
from sango_policy.reward import reward_preset
from sango_policy.training import TrainConfig
from sango_policy.vec_env import SangoVecEnv
from sango_tools.benchmarks import _Learner

SHIPPED = "sango_policy/sango_policy/models/mosang-eval-grouping.zip"


class PrepareDuringUpdate(BaseCallback):  # type: ignore[misc]
    def __init__(self, local: SangoVecEnv) -> None:
        super().__init__()
        self.local, self.stop, self.thread, self.started = local, threading.Event(), None, 0

    def _run(self) -> None:
        while not self.stop.is_set() and self.local.prepare_one():
            self.started += 1

    def _on_rollout_end(self) -> None:
        self.stop.clear()
        self.thread = threading.Thread(target=self._run)
        self.thread.start()

    def _on_rollout_start(self) -> None:
        if self.thread is not None:
            self.stop.set()
            self.thread.join()
            self.thread = None

    def _on_training_end(self) -> None:
        self._on_rollout_start()

    def _on_step(self) -> bool:
        return True


def main() -> int:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 4096
    model = load_ppo(SHIPPED)
    obs_cfg = model_observation_config(SHIPPED)
    names = ("env-1", "env-2", "env-3")

    def make_env() -> SangoEnv:
        return SangoEnv(
            scenario=names[0], scenarios=names, reward=reward_preset("social"), observation=obs_cfg
        )

    cfg = TrainConfig()
    learner = _Learner(
        make_env, cfg.n_envs, cfg.env_processes, model, SangoVecEnv, cfg.local_envs()
    )
    local = learner.venv._local  # the learner's own shard
    rates: dict[str, list[float]] = {"without": [], "with": []}
    started = []
    try:
        for r in range(rounds):
            for side in ("with", "without") if r % 2 == 0 else ("without", "with"):
                cb = PrepareDuringUpdate(local) if side == "with" else None
                n0, t0 = learner.model.num_timesteps, time.perf_counter()
                learner.model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=cb)
                rates[side].append((learner.model.num_timesteps - n0) / (time.perf_counter() - t0))
                if cb is not None:
                    started.append(cb.started)
    finally:
        learner.close()
    for side, v in rates.items():
        print(f"{side} the thread: steps/s {', '.join(f'{x:.0f}' for x in v)}")
    ratio = float(np.median(np.array(rates["with"]) / np.array(rates["without"])))
    print(f"episodes the thread started per round: {started}")
    print(f"with/without, median of {rounds} rounds: {ratio:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
