"""What a clairvoyant robot reaches on the evaluation episodes (docs/RESULTS.md).

Usage: .venv/bin/python docs/results/discomfort_bound.py [EPISODES] [OUT.json]
(default 100 episodes, seeds 0..EPISODES-1 as in reproduce.sh; writes
docs/results/bound/bound.json and prints a markdown table).

For every episode, sango_policy.analysis.clairvoyant.plan finds the path of least cost knowing
where every person will be, and the path is replayed through the real world and metrics:
- "personal bound": cost = personal-zone discomfort; its mean is a lower bound on the
  personal-zone discomfort of any policy that reaches the goal (people ignore the robot);
- "+ groups": cost = personal- plus group-zone discomfort (group zones of DBSCAN clusters of
  all people, an approximation of the tracker's; the replay measures the real value);
- "+ groups, 0.25/step": the same plus 0.25 per step, the behaviour-cloning demonstrator.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from sango_policy.analysis.clairvoyant import plan, replay
from sango_sim.scenarios import get_scenario

VARIANTS = {
    "personal bound": {"groups": False, "step_cost": 0.0},
    "+ groups": {"groups": True, "step_cost": 0.0},
    "+ groups, 0.25/step": {"groups": True, "step_cost": 0.25},
}


def main() -> int:
    episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    out = Path(sys.argv[2] if len(sys.argv) > 2 else "docs/results/bound/bound.json")
    rows = []
    for scenario in ("env-1", "env-2", "env-3"):
        cfg = get_scenario(scenario).config
        for name, kw in VARIANTS.items():
            per = []
            for seed in range(episodes):
                p = plan(cfg, seed, **kw)
                s = replay(cfg, p)
                per.append(
                    (
                        s.outcome == "goal",
                        s.discomfort,
                        s.discomfort_people,
                        s.discomfort - s.discomfort_people,
                        s.steps,
                    )
                )
            a = np.array(per, dtype=float)
            rows.append(
                {
                    "scenario": scenario,
                    "planner": name,
                    "episodes": episodes,
                    "success_pct": 100 * a[:, 0].mean(),
                    "discomfort": a[:, 1].mean(),
                    "discomfort_people": a[:, 2].mean(),
                    "discomfort_groups": a[:, 3].mean(),
                    "path_steps": a[:, 4].mean(),
                }
            )
            print(json.dumps(rows[-1]), file=sys.stderr)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")
    print(
        "| scenario | clairvoyant planner | episodes | success % | discomfort | disc. people "
        "| disc. groups | path steps |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['scenario']} | {r['planner']} | {r['episodes']} | {r['success_pct']:.0f} "
            f"| {r['discomfort']:.2f} | {r['discomfort_people']:.2f} "
            f"| {r['discomfort_groups']:.2f} | {r['path_steps']:.1f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
