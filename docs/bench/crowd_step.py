"""The crowd's step in one compiled call against the same step kernel by kernel, in one process.

Usage: .venv/bin/python docs/bench/crowd_step.py [STEPS] [ROUNDS]   (default 400 and 5;
output: docs/bench/crowd-step.txt)

Per scenario: two simulators of the same seed, one crowd stepped by Crowd.step (one call of
sango_sim.pedestrians.crowd_step a step, one more after a substep where someone arrives), the
other by tests/sim/crowd_reference.py (the substeps as they ran before: five kernel calls
each with Python between them). They stay equal bit for bit (checked at the end). Rounds
alternate which goes first; prints microseconds per step and the ratio compiled/reference.
Then what handing arguments to a numba function costs here: a no-op kernel taking one array,
ten arrays, and a numpy Generator with an array (why the arrivals' draws stay in Python).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "sim"))
from crowd_reference import crowd_state, reference_step

from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator


@njit(cache=False)
def _one(a: np.ndarray) -> int:
    return a.shape[0]


@njit(cache=False)
def _ten(a, b, c, d, e, f, g, h, i, j) -> int:  # type: ignore[no-untyped-def]
    return a.shape[0]


@njit(cache=False)
def _rng(rng: np.random.Generator, a: np.ndarray) -> int:
    return a.shape[0]


def _entry_us(fn, args, n: int = 100_000) -> float:  # type: ignore[no-untyped-def]
    fn(*args)
    t = time.perf_counter()
    for _ in range(n):
        fn(*args)
    return (time.perf_counter() - t) / n * 1e6


def main() -> int:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 400
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    print(f"{steps} crowd steps x {rounds} rounds per scenario, after 20 steps of warm-up")
    for name in ("env-1", "env-2", "env-3", "cog-complex"):
        cfg = get_scenario(name).config
        fast, ref = Simulator(cfg, seed=4), Simulator(cfg, seed=4)
        for _ in range(20):
            fast.crowd.step(cfg.dt_s)
            reference_step(ref.crowd, cfg.dt_s)
        spent = {"compiled": 0.0, "reference": 0.0}
        dt = cfg.dt_s
        runs = {
            "compiled": lambda f=fast.crowd, dt=dt: f.step(dt),
            "reference": lambda c=ref.crowd, dt=dt: reference_step(c, dt),
        }
        for r in range(rounds):
            order = ("compiled", "reference") if r % 2 == 0 else ("reference", "compiled")
            for side in order:
                step = runs[side]
                t = time.perf_counter()
                for _ in range(steps):
                    step()
                spent[side] += time.perf_counter() - t
        same = crowd_state(fast.crowd) == crowd_state(ref.crowd)
        a, b = (spent[k] / (steps * rounds) * 1e6 for k in ("compiled", "reference"))
        print(
            f"{name:12s} {fast.crowd.n:3d} people: compiled {a:6.1f} us, kernel by kernel "
            f"{b:6.1f} us, ratio {a / b:.2f}; the same people: {same}"
        )
    x = np.zeros(5)
    rng = np.random.default_rng(0)
    print("handing arguments to a numba function (a no-op kernel):")
    print(f"  one array              {_entry_us(_one, (x,)):6.2f} us")
    print(f"  ten arrays             {_entry_us(_ten, [x] * 10):6.2f} us")
    print(f"  a Generator and array  {_entry_us(_rng, (rng, x)):6.2f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
