"""Where an env step's time goes, on training's envs: timers around the main calls.

Usage: .venv/bin/python docs/bench/step_breakdown.py [SCENARIOS] [STEPS] [--policy MODEL]

SCENARIOS is one scenario or a training mix (env-1,env-2,env-3). The envs are stepped as
training steps one process's envs (train.n_envs SANGO envs in a SangoVecEnv). With --policy the
workload is training's real one: the model's observation, the social objective, actions from
the model's weights (so episodes are a trained agent's); without it, the paper's reward and
uniform random actions. Prints microseconds per env step for each timed call; nested calls are
also counted in their callers, every timer adds about a microsecond, and the model's inference
is not counted.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from timers import Timers

from sango_grouping.tracker import GroupTracker
from sango_policy import vec_env, world
from sango_policy.env import SangoEnv
from sango_policy.metrics import EpisodeStats
from sango_policy.training import TrainConfig
from sango_sim.pedestrians.crowd import Crowd
from sango_sim.sensors.lidar import Lidar
from sango_sim.simulator import Simulator

ROWS = [
    ("env step, all of it", None, None),
    ("simulator step", Simulator, "step"),
    ("  people", Crowd, "step"),
    ("  LiDAR", Lidar, "scan_both"),
    ("episode start (reset)", SangoEnv, "begin"),
    ("  simulator reset", Simulator, "reset"),
    ("group tracker", GroupTracker, "update"),
    ("observation (all envs, one call)", vec_env.SangoVecEnv, "_observe"),
    ("  its compiled call", world, "observe_packed"),
    ("reward", world.SangoWorld, "_step_reward"),
    ("metrics", EpisodeStats, "add"),
]


def workload(policy: str | None) -> tuple[Any, dict[str, Any]]:
    """(model, SangoEnv keyword arguments): with a model zip, training's real workload (the
    model's observation, the social objective, the model to drive the envs); without one,
    (None, {}): the paper's reward and, for the caller, uniform random actions."""
    if not policy:
        return None, {}
    from sango_policy.agents.ppo import load_ppo, model_observation_config
    from sango_policy.reward import reward_preset

    model = load_ppo(policy)  # torch set up as training sets it
    return model, {
        "observation": model_observation_config(policy),
        "grouping": "groups" in model.observation_space.spaces,
        "reward": reward_preset("social"),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="?", default="cog-complex")
    ap.add_argument("steps", nargs="?", type=int, default=5000)
    ap.add_argument("--policy", default=None, help="a model zip: training's real workload")
    args = ap.parse_args()
    names = tuple(args.scenarios.split(","))
    model, kwargs = workload(args.policy)
    n = TrainConfig().n_envs
    venv = vec_env.SangoVecEnv(
        [lambda: SangoEnv(scenario=names[0], scenarios=names, **kwargs) for _ in range(n)]
    )
    timers = Timers(inclusive=True)  # the rows nest
    spent = timers.spent

    for label, owner, name in ROWS:
        if owner is not None and name is not None:
            timers.wrap(owner, name, label)
    venv.seed(0)
    obs = venv.reset()
    rng = np.random.default_rng(0)
    warm = 200
    steps = episodes = 0
    while steps < warm + args.steps:
        if steps == warm:  # compiled kernels loaded, caches filled as in a running training
            spent.clear()
            episodes = 0
        a = model.predict(obs, deterministic=True)[0] if model else rng.integers(9, size=n)
        t0 = time.perf_counter()
        obs, _, dones, _ = venv.step(a)
        spent[ROWS[0][0]] += time.perf_counter() - t0
        episodes += int(dones.sum())
        steps += n
    done = steps - warm
    print(
        f"{args.scenarios}{' (' + args.policy + ')' if args.policy else ''}: "
        f"{1e6 * spent[ROWS[0][0]] / done:.0f} us per env step, {n} envs, {done} steps, "
        f"{done / max(1, episodes):.0f} steps per episode"
    )
    for label, *_ in ROWS[1:]:
        print(f"  {label:34s} {1e6 * spent[label] / done:7.1f} us")
    venv.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
