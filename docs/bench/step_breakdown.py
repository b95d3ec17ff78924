"""Where an env step's time goes: wraps the main calls of one SangoEnv with timers.

Usage: .venv/bin/python docs/bench/step_breakdown.py [SCENARIO] [STEPS]
Prints microseconds per env step for each wrapped call (nested calls are also counted in
their callers; the timers add about a microsecond each).
"""

from __future__ import annotations

import sys
import time
from collections import defaultdict
from typing import Any

import numpy as np

from sango_policy import world as world_mod
from sango_policy.env import SangoEnv
from sango_sim.pedestrians import orca


def main() -> int:
    scenario = sys.argv[1] if len(sys.argv) > 1 else "cog-complex"
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
    env = SangoEnv(scenario=scenario)
    env.reset(seed=0)
    spent: dict[str, float] = defaultdict(float)

    def timed(owner: Any, name: str, label: str) -> None:
        f = getattr(owner, name)

        def wrapper(*a: Any, **k: Any) -> Any:
            t = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                spent[label] += time.perf_counter() - t

        setattr(owner, name, wrapper)

    w = env.world
    timed(w.sim, "step", "simulator step")
    timed(w.sim, "reset", "simulator reset")
    timed(w.sim.lidar.__class__, "scan_both", "  LiDAR")
    timed(orca.OrcaCrowd, "velocities", "  ORCA (pyrvo)")
    timed(w, "_track", "group tracker")
    timed(w, "observe", "observation")
    timed(world_mod, "compute_reward", "reward")
    timed(w.stats.__class__, "add", "metrics")
    acts = np.random.default_rng(0).integers(0, 9, steps + 500).tolist()

    def run(actions: list[int]) -> float:
        t = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return time.perf_counter() - t

    run(acts[:500])  # warm-up (compiled kernels, caches)
    spent.clear()
    total = run(acts[500:])
    print(f"{scenario}: {1e6 * total / steps:.0f} us per env step ({steps} random-action steps)")
    order = ["simulator step", "  ORCA (pyrvo)", "  LiDAR", "simulator reset", "group tracker",
             "observation", "reward", "metrics"]  # fmt: skip
    for label in order:
        print(f"  {label:18s} {1e6 * spent[label] / steps:7.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
