"""What PPO maximises: the discounted return of the paper-reward PPO agents and of the
predictive planners on the same episodes, at several discounts.

PPO optimises the return discounted by its gamma (0.97, the paper's), not the plain sum that
`sango eval` reports. This script replays episodes seed 0..N-1 of each scenario with each
agent and sums the reward (the paper's, as those agents were trained on) discounted by each
gamma. The agents are the models trained under the paper's reward (docs/results/paper/),
which were the shipped ones when docs/RESULTS.md's table was made; the shipped models are now
trained under the social objective (docs/SOCIAL.md).

Usage: .venv/bin/python docs/results/discounted_return.py [EPISODES] [SCENARIO ...]
(default 50 episodes on env-1 env-2 env-3); prints a Markdown table and writes
docs/results/discounted/discounted.json.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from sango_policy.episode import make_agent, world_config_for
from sango_policy.world import SangoWorld
from sango_sim.scenarios import get_scenario

GAMMAS = (0.97, 0.99, 0.999, 1.0)
PAPER = "docs/results/paper"
AGENTS = (
    (f"{PAPER}/mosang-grouping.zip", True),
    (f"{PAPER}/mosang-nogrouping.zip", False),
    ("predictive", True),
    ("predictive", False),
)


def discounted_returns(scenario: str, policy: str | None, grouping: bool, episodes: int) -> dict:
    cfg = get_scenario(scenario).config
    agent, label = make_agent(policy, scenario, cfg, grouping, seed=0)
    world = SangoWorld(cfg, world_config_for(agent, grouping), seed=0)
    sums = {g: [] for g in GAMMAS}
    discomfort = []
    for k in range(episodes):
        world.reset(k)
        agent.reset(world.sim)
        obs = world.observe()
        ret = dict.fromkeys(GAMMAS, 0.0)
        t = 0
        while True:
            a = agent.act(world, obs)
            info, terms = world.step(a)
            obs = world.observe()
            for g in GAMMAS:
                ret[g] += g**t * terms.total
            t += 1
            if info.reached_goal or info.timeout:
                break
        for g in GAMMAS:
            sums[g].append(ret[g])
        discomfort.append(world.stats.discomfort)
    return {
        "scenario": scenario,
        "agent": label,
        "grouping": grouping,
        "episodes": episodes,
        "discomfort": float(np.mean(discomfort)),
        "return": {str(g): float(np.mean(v)) for g, v in sums.items()},
    }


def main() -> int:
    args = sys.argv[1:]
    episodes = int(args.pop(0)) if args and args[0].isdigit() else 50
    scenarios = args or ["env-1", "env-2", "env-3"]
    rows = [
        discounted_returns(s, policy, grouping, episodes)
        for s in scenarios
        for policy, grouping in AGENTS
    ]
    print("| scenario | agent | discomfort | " + " | ".join(f"return, gamma {g}" for g in GAMMAS))
    print("|---|---|---|" + "---|" * len(GAMMAS))
    for r in rows:
        cells = " | ".join(f"{r['return'][str(g)]:.0f}" for g in GAMMAS)
        print(f"| {r['scenario']} | {r['agent']} | {r['discomfort']:.2f} | {cells} |")
    out = Path("docs/results/discounted/discounted.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
