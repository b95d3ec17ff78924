"""How much of an env step runs outside the numba kernels: about what batching across envs
could take off.

Usage: .venv/bin/python docs/bench/glue_share.py [SCENARIOS] [STEPS] [--policy MODEL] [--rounds R]
(output: docs/bench/glue-share.txt)

The issue's structure-of-arrays core would make one compiled call per subsystem over all envs
instead of one per env. What that can take off is the work done outside the kernels (the
interpreter, numpy and scipy calls, building the step's objects) and the calls' own entry
cost (numba's dispatch: type checks and unboxing of every argument); the kernels' work stays.
This script measures both on training's envs (train.n_envs SANGO envs in one SangoVecEnv;
with --policy, training's real workload driven by the model's weights, as in
step_breakdown.py), in R interleaved rounds of:

1. the env step as it is, µs per env step;
2. the same steps again (same seeds, same actions) with a timer around every call into a
   compiled kernel of sango_sim, sango_grouping and sango_policy, and around step_breakdown.py's
   rows: the time inside the kernels (their entry cost included), per row too, and the number
   of calls per env step. Then the timers are taken out again.

"Outside kernels" = (1) minus the time inside kernels, per round; medians are printed. Each
kernel timer's window holds a little more than the call (measured on a no-op kernel and taken
off each call), and each timer slows what encloses it (measured the same way and taken off
each row per kernel call inside it). numba's entry cost per call is measured on no-op kernels
with 0, 4 and 12 array arguments. Not everything outside the kernels would go in a batch:
scipy's image operations at resets, numpy on whole grids, and the per-env bookkeeping (infos,
reward terms, episode records) stay in some form, so "outside kernels" is an estimate of what
batching could take off, not a bound.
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

from step_breakdown import ROWS, workload  # imported before patching, with what it imports

from sango_policy import vec_env
from sango_policy.env import SangoEnv
from sango_policy.training import TrainConfig

PACKAGES = ("sango_sim", "sango_grouping", "sango_policy")
WARMUP_STEPS = 400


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
    """µs per call of a no-op kernel, minus an empty Python call's cost with the same
    arguments."""
    xs = [np.zeros(8) for _ in range(12)]
    _noop0(), _noop4(*xs[:4]), _noop12(*xs)

    def empty(*a: Any) -> int:
        return 0

    four, twelve = xs[:4], xs
    return {
        "0 arrays": _median_us(_noop0) - _median_us(empty),
        "4 arrays": _median_us(lambda: _noop4(*four)) - _median_us(lambda: empty(*four)),
        "12 arrays": _median_us(lambda: _noop12(*twelve)) - _median_us(lambda: empty(*twelve)),
    }


class Timers:
    """Timers around every kernel the three packages' modules hold (under every name each
    module holds it: ``from .kernels import f`` binds it in the importer too) and around
    step_breakdown.py's rows; :meth:`install` and :meth:`remove` put them in and take them
    out. Calls from one kernel into another stay inside compiled code and are not counted.
    A kernel call's time is also added to every row running at the time."""

    def __init__(self) -> None:
        self.spent: dict[str, float] = defaultdict(float)
        self.calls: Counter[str] = Counter()
        self.row_s: dict[str, float] = defaultdict(float)
        self.row_in: dict[str, float] = defaultdict(float)
        self.row_calls: Counter[str] = Counter()
        self._active: list[str] = []
        self._saved: list[tuple[Any, str, Any, bool]] = []
        self._wrappers: dict[int, Any] = {}

    def clear(self) -> None:
        for d in (self.spent, self.calls, self.row_s, self.row_in, self.row_calls):
            d.clear()

    def kernel_wrapper(self, f: Any, label: str) -> Any:
        perf, spent, calls = time.perf_counter, self.spent, self.calls
        active, row_in, row_calls = self._active, self.row_in, self.row_calls

        def wrapper(*a: Any, **k: Any) -> Any:
            t0 = perf()
            try:
                return f(*a, **k)
            finally:
                dt = perf() - t0
                spent[label] += dt
                calls[label] += 1
                for row in active:
                    row_in[row] += dt
                    row_calls[row] += 1

        return wrapper

    def install(self) -> None:
        for name, mod in list(sys.modules.items()):
            if mod is None or name.split(".")[0] not in PACKAGES:
                continue
            for attr, val in list(vars(mod).items()):
                if isinstance(val, CPUDispatcher):
                    if id(val) not in self._wrappers:
                        label = f"{val.py_func.__module__}.{val.__name__}"
                        self._wrappers[id(val)] = self.kernel_wrapper(val, label)
                    self._saved.append((mod, attr, val, False))
                    setattr(mod, attr, self._wrappers[id(val)])
        perf, active, row_s = time.perf_counter, self._active, self.row_s
        for label, owner, name in ROWS:
            if owner is None or name is None:
                continue
            f = getattr(owner, name)
            inherited = name not in vars(owner)

            def wrapper(*a: Any, _f: Any = f, _l: str = label.strip(), **k: Any) -> Any:
                active.append(_l)
                t0 = perf()
                try:
                    return _f(*a, **k)
                finally:
                    row_s[_l] += perf() - t0
                    active.pop()

            self._saved.append((owner, name, f, inherited))
            setattr(owner, name, wrapper)

    def remove(self) -> None:
        for owner, name, f, inherited in reversed(self._saved):
            if inherited:
                delattr(owner, name)
            else:
                setattr(owner, name, f)
        self._saved.clear()


def timer_costs() -> tuple[float, float]:
    """(µs a kernel timer's window holds beyond the call, µs a kernel timer adds to what
    encloses it), on a no-op kernel."""
    t = Timers()
    wrapped = t.kernel_wrapper(_noop0, "noop")
    n = 200000
    for _ in range(n):
        wrapped()
    bare = _median_us(_noop0)
    window = t.spent["noop"] / n * 1e6 - (bare - _median_us(lambda: None))
    return window, _median_us(wrapped) - bare


def run(make: Any, n: int, steps: int, model: Any, warm: Any = None) -> float:
    """µs per env step over ``steps`` env steps of ``n`` envs (the model's inference not
    counted), after WARMUP_STEPS env steps of warm-up (then ``warm()`` is called); the same
    seeds and actions every time."""
    venv = vec_env.SangoVecEnv([make for _ in range(n)])
    venv.seed(0)
    obs = venv.reset()
    rng = np.random.default_rng(0)
    env_s = 0.0
    done = timed = 0
    warmed = False
    while timed < steps:
        if not warmed and done >= WARMUP_STEPS:
            warmed, env_s = True, 0.0
            if warm is not None:
                warm()
        a = model.predict(obs, deterministic=True)[0] if model else rng.integers(9, size=n)
        t0 = time.perf_counter()
        obs = venv.step(a)[0]
        env_s += time.perf_counter() - t0
        done += n
        timed += n if warmed else 0
    venv.close()
    return env_s / timed * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="?", default="cog-complex")
    ap.add_argument("steps", nargs="?", type=int, default=4000)
    ap.add_argument("--policy", default=None, help="a model zip: training's real workload")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (medians)")
    args = ap.parse_args()
    names = tuple(args.scenarios.split(","))
    model, kwargs = workload(args.policy)
    n = TrainConfig().n_envs

    def make() -> Any:
        return SangoEnv(scenario=names[0], scenarios=names, **kwargs)

    run(make, n, WARMUP_STEPS, model)  # compile and warm every path once
    entry = entry_costs()
    window, added = timer_costs()
    timers = Timers()
    rounds: list[dict[str, Any]] = []
    for _ in range(args.rounds):
        plain = run(make, n, args.steps, model)
        timers.install()
        try:
            with_timers = run(make, n, args.steps, model, warm=timers.clear)
        finally:
            timers.remove()
        per_step = 1e6 / args.steps
        ncalls = sum(timers.calls.values()) / args.steps
        inside = sum(timers.spent.values()) * per_step - ncalls * window
        rows = {}
        for label, *_ in ROWS[1:]:
            r = label.strip()
            c = timers.row_calls[r] / args.steps
            k = timers.row_in[r] * per_step - c * window
            rows[r] = (timers.row_s[r] * per_step - c * added, k)
        kernels = {
            name: (t * per_step - timers.calls[name] / args.steps * window, timers.calls[name])
            for name, t in timers.spent.items()
        }
        rounds.append(
            {"plain": plain, "timed": with_timers, "inside": inside, "calls": ncalls,
             "rows": rows, "kernels": kernels}
        )  # fmt: skip

    def med(f: Any) -> float:
        return float(np.median([f(r) for r in rounds]))

    plain, inside = med(lambda r: r["plain"]), med(lambda r: r["inside"])
    outside = med(lambda r: r["plain"] - r["inside"])
    share = med(lambda r: (r["plain"] - r["inside"]) / r["plain"])
    what = f"driven by {args.policy}" if model else "uniform random actions"
    print(f"{args.scenarios}: {n} envs in one SangoVecEnv, {args.steps} env steps a run ({what})")
    print(f"us per env step, medians of {args.rounds} interleaved rounds")
    each = ", ".join(f"{r['plain']:.1f}" for r in rounds)
    shares = ", ".join(f"{(r['plain'] - r['inside']) / r['plain']:.1%}" for r in rounds)
    print(f"  env step as it is                            {plain:8.1f}   (rounds: {each})")
    print(f"  env step with the timers in                  {med(lambda r: r['timed']):8.1f}")
    print(f"  inside compiled kernels (entry included)     {inside:8.1f}")
    print(f"  outside them                                 {outside:8.1f}   ({share:.0%})")
    print(f"    share outside, each round: {shares}")
    print(f"  kernel calls per env step                    {med(lambda r: r['calls']):8.1f}")
    print(
        f"  a kernel timer: window beyond the call {window:.2f} us, added around it "
        f"{added:.2f} us (both taken off)"
    )
    print(
        "  numba's entry cost per call of a no-op kernel (us): "
        + ", ".join(f"{k} {v:.2f}" for k, v in entry.items())
    )
    print("by part (step_breakdown.py's rows; nested rows are also in their parents):")
    print("  us per env step in all, inside kernels, outside them (medians)")
    for label, *_ in ROWS[1:]:
        parts = [x["rows"][label.strip()] for x in rounds]
        t = float(np.median([p[0] for p in parts]))
        k = float(np.median([p[1] for p in parts]))
        out = float(np.median([p[0] - p[1] for p in parts]))
        print(f"  {label:36s}{t:7.1f}{k:7.1f}{out:7.1f}")
    print("kernels by time (us per env step, calls per env step; the last round)")
    last = rounds[-1]["kernels"]
    for name, (t, c) in sorted(last.items(), key=lambda kv: -kv[1][0])[:20]:
        print(f"  {name:58s}{t:7.1f}{c / args.steps:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
