"""Warm-start demonstrations: one process against two, and lockstep episodes, on the shipped mix.

Usage: .venv/bin/python docs/bench/demo_speed.py DEMONSTRATOR PAIRS   (e.g. predictive 6000)
Prints the time per (observation, action) pair for each (lockstep, processes) setting and
whether its pairs equal the first setting's (they are meant to be identical).
"""

import sys
import time

from sango_policy.observation import ObservationConfig
from sango_policy.pretrain import collect_demos


def main() -> int:
    demonstrator, n = sys.argv[1], int(sys.argv[2])
    obs_cfg = ObservationConfig(move_features=True)  # the shipped models' observation
    ref = None
    for lockstep, processes in ((1, 1), (8, 1), (1, 2)):
        t = time.perf_counter()
        obs, act = collect_demos(
            ("env-1", "env-2", "env-3"),
            True,
            n,
            0,
            demonstrator=demonstrator,
            observation=obs_cfg,
            lockstep=lockstep,
            processes=processes,
        )
        dt = time.perf_counter() - t
        same = ref is None or (
            ref[1].tobytes() == act.tobytes()
            and all(ref[0][k].tobytes() == obs[k].tobytes() for k in obs)
        )
        ref = ref or (obs, act)
        print(
            f"{demonstrator} {n} pairs, lockstep {lockstep}, processes {processes}: {dt:.1f} s "
            f"({1e6 * dt / n:.0f} us a pair), same pairs as the first: {same}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
