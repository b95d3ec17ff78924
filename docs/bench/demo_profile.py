"""Where a warm-start demonstration pair's time goes, under cProfile (which slows Python more
than compiled code, so shares are indicative).

Usage: .venv/bin/python docs/bench/demo_profile.py DEMONSTRATOR PAIRS   (e.g. predictive 1500)
Collects PAIRS pairs of the shipped mix in one process, after 200 unprofiled ones (kernels
loaded), and prints the profiled time per pair and the share of it under the main calls.
"""

import cProfile
import pstats
import sys
import time

from sango_policy.observation import ObservationConfig
from sango_policy.pretrain import collect_demos

PARTS = (  # (label, file suffix, function): cumulative time under these
    ("demonstrator's act (all of it)", "agents/predictive.py", "act"),
    ("  its compiled search", "sango_policy/lattice_search.py", "search_compiled"),
    ("  its lattice window", "sango_policy/lattice_search.py", "window"),
    ("  the episode's lattice", "sango_policy/lattice_search.py", "of"),
    ("waypoint demonstrator's act", "agents/baselines.py", "act"),
    ("simulator step and tracker", "sango_policy/world.py", "step_unpriced"),
    ("observation", "sango_policy/world.py", "world_observation_rows"),
    ("episode starts", "sango_policy/pretrain.py", "start"),
)


def main() -> int:
    demonstrator, n = sys.argv[1], int(sys.argv[2])
    kw = {"demonstrator": demonstrator, "observation": ObservationConfig(move_features=True)}
    mix = ("env-1", "env-2", "env-3")
    collect_demos(mix, True, 200, 1, **kw)
    prof = cProfile.Profile()
    t = time.perf_counter()
    prof.enable()
    collect_demos(mix, True, n, 0, **kw)
    prof.disable()
    total = time.perf_counter() - t
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    print(f"{demonstrator} {n} pairs, profiled: {1e6 * total / n:.0f} us a pair")
    for label, path, func in PARTS:
        cum = sum(v[3] for (f, _, name), v in stats.items() if f.endswith(path) and name == func)
        if cum:
            print(f"  {label:34s} {1e6 * cum / n:7.0f} us ({cum / total:.0%})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
