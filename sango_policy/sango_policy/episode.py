"""Run episodes of any agent (PPO model or baseline) through a SangoWorld."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sango_sim.config import SimConfig

from .agents.ppo import PpoAgent, model_observation_config
from .agents.registry import PLANNED, planned_label
from .errors import PolicyError
from .metrics import EpisodeStats
from .models import shipped_model_path
from .observation import ObservationConfig, observation_space
from .world import SangoWorld, WorldConfig


@dataclass
class EpisodeResult:
    outcome: str  # "goal" | "timeout" | "stopped"
    steps: int
    stats: EpisodeStats


def make_agent(
    policy: str | None,
    scenario: str,
    cfg: SimConfig,
    grouping: bool,
    seed: int = 0,
    default_fallback: str | None = None,
) -> tuple[Any, str]:
    """(agent, label) for a policy argument: a baseline name, a model path, or None (shipped)."""
    if policy is None:
        path = shipped_model_path(scenario, grouping, cfg.world.kind)
        if path is None:
            if default_fallback is None:
                raise PolicyError(
                    f"no shipped model for scenario {scenario!r} "
                    f"({'with' if grouping else 'without'} grouping); pass --policy"
                )
            policy = default_fallback
        else:
            policy = str(path)
    if policy in PLANNED:
        return PLANNED[policy](grouping, seed), planned_label(policy, grouping)
    obs_cfg = model_observation_config(policy)
    return PpoAgent(policy, observation_space(obs_cfg, grouping), observation=obs_cfg), Path(
        policy
    ).name


def world_config_for(agent: Any, grouping: bool) -> WorldConfig:
    """The WorldConfig an agent from :func:`make_agent` acts in (a PPO agent's observations
    are built as its model was trained)."""
    obs = agent.observation or ObservationConfig()
    return WorldConfig(grouping=grouping, observation=obs)


def run_episode(
    world: SangoWorld,
    agent: Any,
    seed: int | None = None,
    on_step: Callable[..., None] | None = None,
    max_steps: int | None = None,
    on_record: Callable[[SangoWorld, int, str, str | None], None] | None = None,
) -> EpisodeResult:
    """One episode from reset to goal or timeout; ``on_step(sim, groups, prev, outcome)``."""
    world.reset(seed)
    agent.reset(world.sim)
    obs = world.observe()
    if on_step:
        on_step(world.sim, world.groups, world.previous_groups, None)
    outcome = "stopped"
    while True:
        a = agent.act(world, obs)
        info, _ = world.step(a)
        obs = world.observe()
        done = info.reached_goal or info.timeout
        out = "goal" if info.reached_goal else ("timeout" if info.timeout else None)
        if on_record:
            on_record(world, a, info.collision, out)
        if on_step:
            on_step(world.sim, world.groups, world.previous_groups, out)
        if done:
            outcome = out or "stopped"
            break
        if max_steps is not None and world.sim.t >= max_steps:
            break
    world.stats.outcome = outcome if outcome != "stopped" else world.stats.outcome
    return EpisodeResult(outcome, world.sim.t, world.stats)
