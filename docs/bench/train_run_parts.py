"""Where a real training run's time goes, in the learner's process and in its helper's.

Usage: .venv/bin/python docs/bench/train_run_parts.py [STEPS] [OUT]
(outputs: docs/bench/train-run-parts/, before-R.txt at a5f5e73 and after-R.txt at 43841b2)

Runs `sango train --seed 0 --scenario env-1,env-2,env-3 --steps STEPS` (the default config:
the waypoint warm start, then PPO with 4 envs in 2 processes) through
sango_policy.training.train, into OUT (default: a temporary directory), with timers around
the main calls in the learner (inclusive: indented rows are part of the row above them) and
in the helper process (which writes its own rows when it ends). Prints seconds in all and
microseconds per call. A reset (SangoEnv.begin) either starts its episode inline (several
milliseconds) or takes one started ahead (next to nothing); episodes are started ahead by
prepare_one, in the helper while it is idle or the learner starts one inline, in the learner
while it waits for a helper that starts one inline.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from stable_baselines3 import PPO
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import VecNormalize
from timers import Timers

from sango_policy import env, training, vec_env

LEARNER = [
    ("rollouts (SB3's collect_rollouts)", OnPolicyAlgorithm, "collect_rollouts"),
    ("  vector step (VecNormalize's)", VecNormalize, "step_wait"),
    ("    vector step (ShardedVecEnv's)", vec_env.ShardedVecEnv, "step_wait"),
    ("      the learner's own shard", vec_env.SangoVecEnv, "step_wait"),
    ("        env steps", env.SangoEnv, "advance"),
    ("        resets (an episode started inline or ahead)", env.SangoEnv, "begin"),
    ("        observation (one call)", vec_env.SangoVecEnv, "_observe"),
    ("      waiting for the helper, work meanwhile included", vec_env._StepChannel, "reply"),
    ("        episode starts ahead, while waiting", vec_env.SangoVecEnv, "prepare_one"),
    ("        people ahead, while waiting", vec_env.SangoVecEnv, "step_ahead_one"),
    ("  policy forward", ActorCriticPolicy, "forward"),
    ("PPO update", PPO, "train"),
]
HELPER = [
    ("answering steps", vec_env._StepChannel, "answer"),
    ("  resets (an episode started inline or ahead)", env.SangoEnv, "begin"),
    ("people ahead, after answering", vec_env.SangoVecEnv, "step_ahead"),
    (
        "episode starts ahead (idle, or the learner starting one)",
        vec_env.SangoVecEnv,
        "prepare_one",
    ),
]


def _table(timers: Timers, rows: list, calls: dict[str, int]) -> list[str]:
    out = []
    for label, *_ in rows:
        s, n = timers.spent.get(label, 0.0), calls.get(label, 0)
        per = f"{s / n * 1e6:9.0f} us/call" if n else ""
        out.append(f"  {label:52s} {s:7.2f} s {n:7d} calls {per}")
    return out


def _timed(rows: list) -> tuple[Timers, dict[str, int]]:
    timers = Timers(inclusive=True)
    calls: dict[str, int] = {}
    for label, owner, name in rows:
        timers.wrap(owner, name, label)
        inner = getattr(owner, name)

        def counted(*a, _f=inner, _label=label, **k):  # type: ignore[no-untyped-def]
            calls[_label] = calls.get(_label, 0) + 1
            return _f(*a, **k)

        setattr(owner, name, counted)
    return timers, calls


def main() -> int:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 30_000
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(tempfile.mkdtemp()) / "run"
    helper_rows = Path(tempfile.mkdtemp()) / "helper.txt"
    helper = vec_env._helper

    def timed_helper(*a, **k):  # type: ignore[no-untyped-def]
        # In the forked helper: its own timers, written out when it ends.
        timers, calls = _timed(HELPER)
        t0 = time.perf_counter()
        try:
            return helper(*a, **k)
        finally:
            lines = [f"helper process, {time.perf_counter() - t0:.2f} s from fork to close"]
            helper_rows.write_text("\n".join(lines + _table(timers, HELPER, calls)) + "\n")

    vec_env._helper = timed_helper
    timers, calls = _timed(LEARNER)
    t0 = time.perf_counter()
    training.train(("env-1", "env-2", "env-3"), True, steps, 0, out, progress=False)
    wall = time.perf_counter() - t0
    before = json.loads((out / "run.json").read_text())["seconds_before_ppo"]
    episodes = sum(1 for _ in (out / "episodes.csv").open()) - 1
    print(
        f"sango train --seed 0 --scenario env-1,env-2,env-3 --steps {steps}: {wall:.2f} s, "
        f"{before:.2f} s before PPO, {wall - before:.2f} s from there; "
        f"{episodes} episodes, {steps / max(1, episodes):.1f} steps each"
    )
    print("learner process")
    print("\n".join(_table(timers, LEARNER, calls)))
    print(helper_rows.read_text(), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
