"""``sango eval``: N seeded episodes, the metrics table, JSON and per-step trajectories."""

from __future__ import annotations

import json
from typing import IO, Any

from sango_sim.config import SimConfig

from .episode import make_agent, run_episode, world_config_for
from .metrics import summarise
from .world import SangoWorld


def evaluate(
    label: str,
    cfg: SimConfig,
    episodes: int,
    seed: int,
    policy: str | None,
    grouping: bool,
    trajectories: IO[str] | None = None,
    progress: Any = None,
) -> dict[str, Any]:
    """Run ``episodes`` episodes (episode k uses seed + k) and summarise them."""
    agent, policy_label = make_agent(policy, label, cfg, grouping, seed=seed)
    world = SangoWorld(cfg, world_config_for(agent, grouping), seed=seed)
    stats = []
    for k in range(episodes):

        def record(
            w: SangoWorld, action: int, collision: str, outcome: str | None, k: int = k
        ) -> None:
            if trajectories is None:
                return
            s = w.sim
            row = {
                "episode": k,
                "t": s.t,
                "dt_s": s.config.dt_s,
                "agent": [float(v) for v in s.agent_xy],
                "goal": [float(v) for v in s.goal_xy],
                "people": [[float(x), float(y)] for x, y in s.crowd.pos],
                "people_radius_m": s.crowd.radius_m,
                "agent_radius_m": s.config.agent.radius_m,
                "groups": [
                    {"members": [int(i) for i in g.members], "core": [int(i) for i in g.core]}
                    for g in w.groups
                    if g.visible
                ],
                "action": int(action),
                "collision": collision,
                "outcome": outcome,
            }
            trajectories.write(json.dumps(row) + "\n")

        res = run_episode(world, agent, seed=seed + k, on_record=record)
        stats.append(res.stats)
        if progress is not None:
            progress(k + 1, res.outcome)
    return {
        "scenario": label,
        "episodes": episodes,
        "seed": seed,
        "policy": policy_label,
        "grouping": grouping,
        "metrics": summarise(stats),
    }


def result_json(result: dict[str, Any]) -> str:
    """An :func:`evaluate` result as its JSON file holds it (docs/results/)."""
    return json.dumps(result, indent=2, sort_keys=False) + "\n"
