"""Which paths does a training objective prefer? Discounted returns of the same episodes
under the paper's reward and under the social objective, before any training.

Each agent (the PPO models trained under the paper's reward, the ones trained under the social
objective, the predictive planner with and without group zones) drives episodes of env-1..3;
every step is priced under each objective with :meth:`SangoWorld.reward_terms`, and the
return is discounted at the objective's gamma. Under an objective whose reward has
``contact_ends``, a path's return stops at its first contact with a person (the episode
would end there in training).

Usage: .venv/bin/python docs/results/objective.py [--episodes N] [--first-seed S] [--json F]
[SCENARIO ...]. Tuned on seeds 0..29 (``--first-seed 0 --episodes 30``); the committed table
is seeds 1000..1049 (the defaults), which the weights never saw.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from sango_policy.episode import make_agent, world_config_for
from sango_policy.reward import REWARD_PRESETS, RewardConfig
from sango_policy.world import SangoWorld
from sango_sim.scenarios import get_scenario

GAMMA = 0.97
OLD_MODELS = {
    True: "docs/results/paper/mosang-grouping.zip",
    False: "docs/results/paper/mosang-nogrouping.zip",
}
SHIPPED = "sango_policy/sango_policy/models/mosang-eval-{}.zip"
AGENTS = (  # (label, policy, agent's grouping)
    ("PPO, social objective (shipped)", SHIPPED.format("grouping"), True),
    ("PPO without grouping, social objective (shipped)", SHIPPED.format("nogrouping"), False),
    ("PPO, paper reward", OLD_MODELS[True], True),
    ("PPO without grouping, paper reward", OLD_MODELS[False], False),
    ("predictive planner, groups", "predictive", True),
    ("predictive planner", "predictive", False),
)


def objectives(sweep: tuple[tuple[float, ...], ...] = ()) -> dict[str, tuple[RewardConfig, bool]]:
    """name -> (reward, grouping) of each objective priced: the presets, then the social
    objective with each ``sweep`` entry's (personal_zone, group_zone[, zeta[, step[,
    contact]]]) as positive costs, the rest the social preset's."""
    paper, social = REWARD_PRESETS["paper"], REWARD_PRESETS["social"]
    out = {
        "paper, grouping": (paper, True),
        "paper, without grouping": (paper, False),
        "social, grouping": (social, True),
        "social, without grouping": (social, False),
    }
    for w in sweep:
        wp, wg = w[0], w[1]
        zeta = w[2] if len(w) > 2 else social.zeta
        step = -w[3] if len(w) > 3 else social.step
        contact = -w[4] if len(w) > 4 else social.collision_person
        cfg = replace(
            social,
            personal_zone=-wp,
            group_zone=-wg,
            zeta=zeta,
            step=step,
            collision_person=contact,
            collision_core=contact,
        )
        tag = "/".join(f"{x:g}" for x in w)
        out[f"social {tag}, grouping"] = (cfg, True)
        out[f"social {tag}, without grouping"] = (cfg, False)
    return out


def episode_returns(
    scenario: str,
    policy: str,
    grouping: bool,
    seeds: range,
    objs: dict[str, tuple[RewardConfig, bool]],
) -> dict:
    cfg = get_scenario(scenario).config
    agent, _ = make_agent(policy, scenario, cfg, grouping, seed=0)
    world = SangoWorld(cfg, world_config_for(agent, grouping), seed=0)
    rets: dict[str, list[float]] = {k: [] for k in objs}
    contact_ended: dict[str, int] = dict.fromkeys(objs, 0)
    discomfort = []
    for seed in seeds:
        world.reset(seed)
        agent.reset(world.sim)
        obs = world.observe()
        ret = dict.fromkeys(objs, 0.0)
        alive = dict.fromkeys(objs, True)
        t = 0
        while True:
            info, _ = world.step(agent.act(world, obs))
            obs = world.observe()
            for k, (rcfg, g) in objs.items():
                if alive[k]:
                    ret[k] += GAMMA**t * world.reward_terms(info, rcfg, g).total
                    if rcfg.contact_ends and info.collision == "dynamic":
                        alive[k] = False
                        contact_ended[k] += 1
            t += 1
            if info.reached_goal or info.timeout:
                break
        for k in objs:
            rets[k].append(ret[k])
        discomfort.append(world.stats.discomfort)
    return {
        "discomfort": float(np.mean(discomfort)),
        "return": {k: float(np.mean(v)) for k, v in rets.items()},
        "contact_ended_pct": {k: 100.0 * v / len(seeds) for k, v in contact_ended.items()},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["env-1", "env-2", "env-3"])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--json", default="docs/results/objective/objective.json")
    ap.add_argument(
        "--sweep",
        nargs="*",
        default=[],
        metavar="WP/WG[/ZETA[/STEP[/CONTACT]]]",
        help="also price the social objective with these personal/group zone weights (and "
        "progress weight zeta, step cost, contact cost)",
    )
    args = ap.parse_args()
    objs = objectives(tuple(tuple(float(x) for x in w.split("/")) for w in args.sweep))
    seeds = range(args.first_seed, args.first_seed + args.episodes)
    rows = []
    for s in args.scenarios:
        for label, policy, g in AGENTS:
            r = episode_returns(s, policy, g, seeds, objs)
            rows.append({"scenario": s, "agent": label, **r})
            print(f"{s} {label}: {json.dumps(r)}", flush=True)
    names = list(objs)
    print(f"\nseeds {seeds.start}..{seeds.stop - 1}, returns discounted at gamma {GAMMA}\n")
    print("| scenario | agent | discomfort | " + " | ".join(names) + " |")
    print("|---|---|---|" + "---|" * len(names))
    for r in rows:
        cells = " | ".join(f"{r['return'][n]:.0f}" for n in names)
        print(f"| {r['scenario']} | {r['agent']} | {r['discomfort']:.2f} | {cells} |")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "gamma": GAMMA,
        "seeds": [seeds.start, seeds.stop - 1],
        "social": {k: v for k, v in vars(REWARD_PRESETS["social"]).items()},
    }
    out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
