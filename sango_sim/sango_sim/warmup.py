"""``python -m sango_sim.warmup``: compile the simulator's numba kernels before a first start.

The kernels (:mod:`sango_sim.kernels`) are compiled on their first call and cached on disk
(``__pycache__`` beside the sources, or ``$NUMBA_CACHE_DIR``); a cold cache costs tens of
seconds on the first start after an install, later starts load the cache in about a second.
Warming up runs a few steps of every scenario, so each kernel is compiled for the argument
types the simulator really passes (calling them on made-up inputs could compile other
signatures than the ones a run needs). It covers this package only; the whole stack (the
grouping and policy kernels too) is warmed by ``python -m sango_tools.warmup``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from types import ModuleType
from typing import Any

STEPS = 4
"""Steps per scenario: reset plus a few moves reach every kernel (people, LiDAR, planning)."""


def cache_dir() -> str:
    """Where numba writes the kernel cache: ``$NUMBA_CACHE_DIR``, else each module's
    ``__pycache__`` folder."""
    from numba.core import config

    return str(getattr(config, "CACHE_DIR", "") or "__pycache__ beside each kernel module")


def kernels_in(module: ModuleType) -> dict[str, Any]:
    """The cached numba dispatchers of a module (name -> dispatcher)."""
    from numba.core.caching import NullCache
    from numba.core.registry import CPUDispatcher

    return {
        name: obj
        for name, obj in vars(module).items()
        if isinstance(obj, CPUDispatcher)
        and not isinstance(getattr(obj, "_cache", None), NullCache | None)
    }


def signatures(modules: Iterable[ModuleType]) -> dict[str, int]:
    """``module.kernel`` -> how many signatures it has compiled or loaded in this process
    (a kernel called only from other kernels stays at 0 when its callers load from the
    cache: it is compiled into them)."""
    return {
        f"{m.__name__}.{name}": len(d.signatures)
        for m in modules
        for name, d in kernels_in(m).items()
    }


def kernel_stats(prefix: str = "sango_") -> tuple[int, int]:
    """(compiled, loaded): kernel signatures this process compiled (cache misses) and loaded
    from the cache (hits), over the cached kernels of every imported module named
    ``prefix...`` (the SANGO packages: whatever the process imported)."""
    seen: dict[int, Any] = {}
    for name, module in list(sys.modules.items()):
        if name.startswith(prefix) and module is not None:
            for d in kernels_in(module).values():
                seen[id(d)] = d
    compiled = sum(len(d.stats.cache_misses) for d in seen.values())
    loaded = sum(len(d.stats.cache_hits) for d in seen.values())
    return compiled, loaded


def run_scenarios(names: Iterable[str] | None = None, steps: int = STEPS, seed: int = 0) -> None:
    """Reset and step the simulator of each scenario (all by default) ``steps`` times."""
    from sango_sim.actions import N_ACTIONS
    from sango_sim.scenarios import SCENARIOS, get_scenario
    from sango_sim.simulator import Simulator

    for name in names if names is not None else SCENARIOS:
        sim = Simulator(get_scenario(name).config, seed=seed)
        for k in range(steps):
            sim.step(k % N_ACTIONS)


def timed_warmup(what: str, run: Callable[[int], None], steps: int) -> None:
    """Print what is warmed up and where the cache is, ``run(steps)``, then the time and the
    kernel signatures compiled and loaded (the two warm-up commands' output)."""
    print(f"warming up {what} (cache: {cache_dir()}) ...", flush=True)
    t0 = time.monotonic()
    run(steps)
    compiled, loaded = kernel_stats()
    print(
        f"done in {time.monotonic() - t0:.1f} s: {compiled} kernel signatures compiled, "
        f"{loaded} loaded from the cache",
        flush=True,
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sango_sim.warmup",
        description="Compile (or load from the cache) every numba kernel of the simulator.",
    )
    parser.add_argument("--steps", type=int, default=STEPS, help="steps per scenario")
    args = parser.parse_args(argv)
    timed_warmup("the simulator's numba kernels", lambda n: run_scenarios(steps=n), args.steps)
    return 0


if __name__ == "__main__":
    sys.exit(main())
