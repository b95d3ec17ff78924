"""The observation of training's envs two ways, at the same states: through an
``ObservationInput`` per world (the generic route, which the ROS policy node takes) and packed
straight from the simulators (``world_observation_rows``, what the envs, evaluation and the
demonstrations take).

Usage: .venv/bin/python docs/bench/observe_route.py [STEPS] [--policy MODEL]

Steps one process's envs (train.n_envs SANGO envs of the training mix in a SangoVecEnv) under
the model (default: the shipped mosang-eval-grouping.zip, with its observation), and after
each step observes all of them by both routes, in alternating order, checking the rows are
equal; each route computes the robot's waypoint afresh (the simulator keeps it for the step,
and the env's own observation has already asked for it). Prints the median microseconds per
env of each route and their ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from step_breakdown import workload

from sango_policy.env import SangoEnv
from sango_policy.observation import observation_rows
from sango_policy.training import TrainConfig
from sango_policy.vec_env import SangoVecEnv
from sango_policy.world import world_observation_rows

SHIPPED = "sango_policy/sango_policy/models/mosang-eval-grouping.zip"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("steps", nargs="?", type=int, default=3000)
    ap.add_argument("--policy", default=SHIPPED)
    args = ap.parse_args()
    names = ("env-1", "env-2", "env-3")
    model, kwargs = workload(args.policy)
    n = TrainConfig().n_envs
    venv = SangoVecEnv(
        [lambda: SangoEnv(scenario=names[0], scenarios=names, **kwargs) for _ in range(n)]
    )
    cfg, grouping = kwargs["observation"], kwargs["grouping"]
    worlds = [e.world for e in venv.envs]
    venv.seed(0)
    obs = venv.reset()
    took: dict[str, list[float]] = {"input": [], "packed": []}
    for k in range(200 + args.steps):
        obs, *_ = venv.step(model.predict(obs, deterministic=True)[0])
        order = ("input", "packed") if k % 2 else ("packed", "input")
        rows = {}
        for route in order:
            for w in worlds:  # each route finds the robot's waypoint (cached per step) anew
                w.sim._waypoint = None
            t0 = time.perf_counter()
            if route == "input":
                inputs = [w.observation_input() for w in worlds]
                rows[route] = observation_rows(inputs, cfg, grouping)
            else:
                rows[route] = world_observation_rows(worlds, cfg, grouping)
            if k >= 200:  # kernels compiled and caches filled
                took[route].append((time.perf_counter() - t0) / n)
        if rows["input"].tobytes() != rows["packed"].tobytes():
            raise SystemExit(f"step {k}: the two routes' rows differ")
    a, b = (1e6 * float(np.median(took[r])) for r in ("input", "packed"))
    print(
        f"{args.steps} steps of {n} envs, the same rows every step: per env, ObservationInput "
        f"route {a:.1f} us, packed from the simulators {b:.1f} us ({b / a:.2f}x)"
    )
    venv.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
