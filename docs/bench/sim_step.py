"""The simulator's step alone (people, robot, LiDAR; no tracker, reward or observation).

Usage: .venv/bin/python docs/bench/sim_step.py [STEPS]   (default 8000)

Per scenario of the training mix and cog-complex: one Simulator (seed 0) stepped with uniform
random king moves (seed 0), reset when an episode ends; prints the microseconds per step,
resets left out (docs/bench/episode_start.py times those). Run it at two commits one after
the other (docs/bench/at_rev.sh's run_at for the other one) for a before/after ratio.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator


def main() -> int:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 8000
    for name in ("env-1", "env-2", "env-3", "cog-complex"):
        cfg = get_scenario(name).config
        sim = Simulator(cfg, seed=0)
        actions = np.random.default_rng(0).integers(9, size=steps + 200).tolist()
        spent = 0.0
        for k, a in enumerate(actions):
            t = time.perf_counter()
            info = sim.step(a)
            if k >= 200:  # the first steps warm the caches up
                spent += time.perf_counter() - t
            if info.reached_goal or info.timeout:
                sim.reset()
        print(f"{name:12s} {spent / steps * 1e6:6.1f} us per simulator step")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
