"""A hash of the warm start's demonstration pairs, to compare two commits' pairs.

Usage: .venv/bin/python docs/bench/demo_hash.py DEMONSTRATOR PAIRS   (e.g. predictive 3000)
Collects PAIRS pairs of the shipped mix (grouping on, the shipped models' observation, seed 0)
in one process and prints the sha256 of their actions and observations (first 16 digits).
"""

import hashlib
import sys

from sango_policy.observation import ObservationConfig
from sango_policy.pretrain import collect_demos


def main() -> int:
    demonstrator, n = sys.argv[1], int(sys.argv[2])
    obs, act = collect_demos(
        ("env-1", "env-2", "env-3"),
        True,
        n,
        0,
        demonstrator=demonstrator,
        observation=ObservationConfig(move_features=True),
    )
    h = hashlib.sha256(act.tobytes())
    for k in sorted(obs):
        h.update(obs[k].tobytes())
    print(f"{demonstrator} {n} pairs: {h.hexdigest()[:16]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
