"""How much of an env step is Python around the compiled kernels: what batching across envs
could save at most.

Usage: .venv/bin/python docs/bench/glue_share.py [SCENARIOS] [STEPS] [--policy MODEL]
(output: docs/bench/glue-share.txt)

The issue's structure-of-arrays core would make one compiled call per subsystem over all envs
instead of one per env. What that can remove is the Python between the calls and the calls'
own entry cost (numba's dispatch: type checks and unboxing of every argument); the kernels'
work stays. This script measures both on training's envs (train.n_envs SANGO envs in one
SangoVecEnv; with --policy, training's real workload driven by the model's weights, as in
step_breakdown.py):

1. the env step as it is, µs per env step;
2. the same steps again (same seeds, same actions) with a timer around every call into a
   compiled kernel of sango_sim, sango_grouping and sango_policy: the time inside them (their
   entry cost included) and the number of calls per env step. A timer's own cost is measured
   and taken off;
3. numba's entry cost per call, measured on no-op kernels with 0, 4 and 12 array arguments.

Python share = (1) minus the time inside kernels. The bound on what batching saves is that
share plus the entry cost of all but one call per subsystem, which is generous: the
bookkeeping per env (infos, reward terms, episode records) does not go away in a batch.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numba.core.registry import CPUDispatcher

sys.path.insert(0, str(Path(__file__).resolve().parent))  # step_breakdown.py's rows

from sango_policy import vec_env
from sango_policy.env import SangoEnv
from sango_policy.training import TrainConfig

PACKAGES = ("sango_sim", "sango_grouping", "sango_policy")


@njit
def _noop0() -> int:
    return 0


@njit
def _noop4(a: Any, b: Any, c: Any, d: Any) -> int:
    return a.shape[0]


@njit
def _noop12(
    a: Any, b: Any, c: Any, d: Any, e: Any, f: Any, g: Any, h: Any, i: Any, j: Any, k: Any, m: Any
) -> int:
    return a.shape[0]


def _median_us(f: Any, n: int = 20000) -> float:
    ts = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        ts.append((time.perf_counter() - t0) / n)
    return float(np.median(ts)) * 1e6


def entry_costs() -> dict[str, float]:
    """µs per call of a no-op kernel, minus an empty Python call's cost."""
    xs = [np.zeros(8) for _ in range(12)]
    _noop0(), _noop4(*xs[:4]), _noop12(*xs)

    def empty() -> int:
        return 0

    base = _median_us(empty)
    return {
        "0 arrays": _median_us(_noop0) - base,
        "4 arrays": _median_us(lambda: _noop4(xs[0], xs[1], xs[2], xs[3])) - base,
        "12 arrays": _median_us(lambda: _noop12(*xs)) - base,
    }


ACTIVE: list[str] = []
"""The step_breakdown rows whose call is running (outermost first)."""
IN_ROWS: dict[str, float] = defaultdict(float)
"""Per row: seconds inside compiled kernels during the row's calls."""
ROW_S: dict[str, float] = defaultdict(float)
"""Per row: seconds in the row's calls."""


def patch_rows() -> None:
    """Time step_breakdown.py's rows (simulator step, people, LiDAR, tracker, ...) as it does,
    and note which are running, so that each kernel call's time is also counted in them."""
    from step_breakdown import ROWS

    perf = time.perf_counter
    for label, owner, name in ROWS:
        if owner is None or name is None:
            continue
        f = getattr(owner, name)

        def wrapper(*a: Any, _f: Any = f, _l: str = label.strip(), **k: Any) -> Any:
            ACTIVE.append(_l)
            t0 = perf()
            try:
                return _f(*a, **k)
            finally:
                ROW_S[_l] += perf() - t0
                ACTIVE.pop()

        setattr(owner, name, wrapper)


def patch_kernels() -> tuple[dict[str, float], Counter[str]]:
    """Wrap every compiled kernel the three packages' modules hold, under every name each
    module holds it (``from .kernels import f`` binds it in the importer too). Calls from one
    kernel into another stay inside compiled code and are not counted. A call's time is also
    added to every step_breakdown row running at the time (:func:`patch_rows`)."""
    spent: dict[str, float] = defaultdict(float)
    calls: Counter[str] = Counter()
    wrappers: dict[int, Any] = {}
    perf = time.perf_counter
    for name, mod in list(sys.modules.items()):
        if mod is None or name.split(".")[0] not in PACKAGES:
            continue
        for attr, val in list(vars(mod).items()):
            if not isinstance(val, CPUDispatcher):
                continue
            if id(val) not in wrappers:
                label = f"{val.py_func.__module__}.{val.__name__}"

                def wrapper(*a: Any, _f: Any = val, _l: str = label, **k: Any) -> Any:
                    t0 = perf()
                    try:
                        return _f(*a, **k)
                    finally:
                        dt = perf() - t0
                        spent[_l] += dt
                        calls[_l] += 1
                        for row in ACTIVE:
                            IN_ROWS[row] += dt

                wrappers[id(val)] = wrapper
            setattr(mod, attr, wrappers[id(val)])
    return spent, calls


def in_window_cost() -> float:
    """µs a wrapper's timed window holds beyond the kernel call itself: a wrapped no-op
    kernel's recorded time per call, minus the no-op's own cost measured from outside."""
    spent = [0.0]
    perf = time.perf_counter

    def wrapper() -> Any:
        t0 = perf()
        try:
            return _noop0()
        finally:
            spent[0] += perf() - t0

    n = 200000
    for _ in range(n):
        wrapper()
    per_call = spent[0] / n * 1e6

    def empty() -> int:
        return 0

    return per_call - (_median_us(_noop0) - _median_us(empty))


def run(make: Any, n: int, steps: int, model: Any, warm: Any = None) -> float:
    """µs per env step over ``steps`` env steps of ``n`` envs (the model's inference not
    counted), after 400 steps of warm-up (then ``warm()`` is called); the same seeds and
    actions every time."""
    venv = vec_env.SangoVecEnv([make for _ in range(n)])
    venv.seed(0)
    obs = venv.reset()
    rng = np.random.default_rng(0)
    env_s = 0.0
    done = 0
    while done < steps + 400:
        if done == 400:
            env_s = 0.0
            if warm is not None:
                warm()
        a = model.predict(obs, deterministic=True)[0] if model else rng.integers(9, size=n)
        t0 = time.perf_counter()
        obs = venv.step(a)[0]
        env_s += time.perf_counter() - t0
        done += n
    venv.close()
    return env_s / steps * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="?", default="cog-complex")
    ap.add_argument("steps", nargs="?", type=int, default=4000)
    ap.add_argument("--policy", default=None, help="a model zip: training's real workload")
    args = ap.parse_args()
    names = tuple(args.scenarios.split(","))
    model: Any = None
    kwargs: dict[str, Any] = {}
    if args.policy:
        from sango_policy.agents.ppo import load_ppo, model_observation_config
        from sango_policy.reward import reward_preset

        model = load_ppo(args.policy)
        kwargs = {
            "observation": model_observation_config(args.policy),
            "grouping": "groups" in model.observation_space.spaces,
            "reward": reward_preset("social"),
        }
    n = TrainConfig().n_envs

    def make() -> Any:
        return SangoEnv(scenario=names[0], scenarios=names, **kwargs)

    run(make, n, 400, model)  # compile and warm every path once
    plain = run(make, n, args.steps, model)
    entry = entry_costs()
    w_in = in_window_cost()
    spent, calls = patch_kernels()
    patch_rows()

    def clear() -> None:
        for d in (spent, calls, IN_ROWS, ROW_S):
            d.clear()

    timed = run(make, n, args.steps, model, warm=clear)
    per = {k: (spent[k] / args.steps * 1e6, calls[k] / args.steps) for k in spent}
    ncalls = sum(c for _, c in per.values())
    inside = sum(t for t, _ in per.values()) - ncalls * w_in
    python = plain - inside
    mean_entry = entry["4 arrays"]
    bound = python + ncalls * (n - 1) / n * mean_entry
    what = f"driven by {args.policy}" if model else "uniform random actions"
    print(f"{args.scenarios}: {n} envs in one SangoVecEnv, {args.steps} env steps ({what})")
    print("us per env step")
    print(f"  env step as it is                           {plain:8.1f}")
    print(f"  env step with every kernel call timed        {timed:8.1f}")
    print(f"  inside compiled kernels (entry included)     {inside:8.1f}  ({inside / plain:.0%})")
    print(f"  Python around them                           {python:8.1f}  ({python / plain:.0%})")
    print(f"  kernel calls per env step                    {ncalls:8.1f}")
    print(f"  a timer's window beyond the call (us/call)   {w_in:8.2f}  (taken off)")
    print(
        "  numba's entry cost per call of a no-op kernel (us): "
        + ", ".join(f"{k} {v:.2f}" for k, v in entry.items())
    )
    print(
        f"  most batching across {n} envs could save: the Python share plus (n-1)/n of the "
        f"calls' entry cost at 4 arrays = {bound:.1f} us ({bound / plain:.0%})"
    )
    print("by part (step_breakdown.py's rows, timed in this run; nested rows are also in their")
    print("parents): us per env step in all, inside kernels, and around them")
    for label, *_ in __import__("step_breakdown").ROWS[1:]:
        row = label.strip()
        t, k = ROW_S[row] / args.steps * 1e6, IN_ROWS[row] / args.steps * 1e6
        print(f"  {label:36s}{t:7.1f}{k:7.1f}{t - k:7.1f}")
    print("kernels by time (us per env step, calls per env step)")
    for k, (t, c) in sorted(per.items(), key=lambda kv: -kv[1][0])[:20]:
        print(f"  {k:58s}{t - c * w_in:7.1f}{c:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
