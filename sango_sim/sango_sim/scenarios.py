"""Named scenarios (README, "Worlds and scenarios"): the paper's learning scenarios, example
worlds and evaluation environments, each a SimConfig preset that YAML files may override."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .config import AgentConfig, LidarConfig, PeopleConfig, SimConfig, WorldConfig
from .errors import ConfigError
from .params import load_yaml, override


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    config: SimConfig


def _cog(n_static: int, n_dynamic: int) -> SimConfig:
    return SimConfig(
        world=WorldConfig(
            kind="cog", resolution_m=1.0, width_m=25.0, height_m=25.0, n_static=n_static
        ),
        agent=AgentConfig(
            step_cells=1, min_start_goal_m=12.0, goal_tolerance_m=0.5, clearance_m=0.5
        ),
        people=PeopleConfig(n_dynamic=n_dynamic, plan_cell_m=1.0, substep_s=1.0),
        lidar=LidarConfig(),
        dt_s=1.0,
        tau=100,
    )


def _mosang(
    blueprint: str,
    scale: float,
    n_dynamic: int,
    groups: bool = True,
    min_start_goal_m: float = 8.0,
    tau: int = 200,
) -> SimConfig:
    # The robot moves 5 cells (0.5 m) per king move every 0.5 s: 1 m/s like a walking person.
    people = PeopleConfig(n_dynamic=n_dynamic, plan_cell_m=0.5, substep_s=0.25)
    if not groups:
        people = override(people, {"walking_group_fraction": 0.0, "standing_group_fraction": 0.0})
    return SimConfig(
        world=WorldConfig(
            kind="mosang",
            blueprint=blueprint,
            grid_scale=scale,
            resolution_m=0.1,
            dilation_cells=2,
        ),
        agent=AgentConfig(
            step_cells=5, min_start_goal_m=min_start_goal_m, goal_tolerance_m=0.5, clearance_m=0.5
        ),
        people=people,
        lidar=LidarConfig(),
        dt_s=0.5,
        tau=tau,
    )


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "mosang-simple",
            "MOSANG learning: world-1 hall at scale 0.5, 3 people, no groups",
            _mosang("world-1", 0.5, 3, groups=False),
        ),
        Scenario(
            "mosang-medium",
            "MOSANG learning: world-1 hall at scale 0.5, 30 people, no groups",
            _mosang("world-1", 0.5, 30, groups=False),
        ),
        Scenario(
            "mosang-complex",
            "MOSANG learning: world-1 hall at scale 0.5, 30 people in groups",
            _mosang("world-1", 0.5, 30),
        ),
        Scenario(
            "cog-simple", "COG open hall 25 x 25 m: 10 static squares, 10 people", _cog(10, 10)
        ),
        Scenario(
            "cog-medium", "COG open hall 25 x 25 m: 40 static squares, 30 people", _cog(40, 30)
        ),
        Scenario(
            "cog-complex", "COG open hall 25 x 25 m: 40 static squares, 50 people", _cog(40, 50)
        ),
        Scenario(
            "world-1",
            "example world 1: open hall with pillars, 40 x 30 m, 75 people",
            _mosang("world-1", 1.0, 75, min_start_goal_m=15.0, tau=300),
        ),
        Scenario(
            "world-2",
            "example world 2: four rooms with doors, 40 x 30 m, 30 people",
            _mosang("world-2", 1.0, 30, min_start_goal_m=15.0, tau=300),
        ),
        Scenario(
            "world-3",
            "example world 3: corridors around blocks, 40 x 30 m, 10 people",
            _mosang("world-3", 1.0, 10, min_start_goal_m=15.0, tau=300),
        ),
        Scenario(
            "env-1",
            "evaluation env 1: world-1 at grid scale 0.4 (16 x 12 m), 20 people",
            _mosang("world-1", 0.4, 20),
        ),
        Scenario(
            "env-2",
            "evaluation env 2: world-2 at grid scale 0.55 (22 x 16.5 m), 25 people",
            _mosang("world-2", 0.55, 25),
        ),
        Scenario(
            "env-3",
            "evaluation env 3: world-3 at grid scale 0.7 (28 x 21 m), 30 people",
            _mosang("world-3", 0.7, 30, tau=250),
        ),
    )
}


def get_scenario(name: str) -> Scenario:
    """The named preset; an unknown name lists the valid ones."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ConfigError(f"unknown scenario {name!r} (valid: {', '.join(SCENARIOS)})") from None


def scenario_config(
    name: str, yaml_path: str | Path | None = None, overrides: dict[str, Any] | None = None
) -> SimConfig:
    """A scenario's config with optional YAML-file and dict overrides applied, in that order."""
    cfg = get_scenario(name).config
    if yaml_path is not None:
        cfg = override(cfg, load_yaml(yaml_path))
    if overrides:
        cfg = override(cfg, overrides)
    return cfg


def blueprint_config(
    path: str, dynamic: int | None = None, grid_scale: float | None = None
) -> SimConfig:
    """A MOSANG config for a user's blueprint (``sango eval/render --blueprint``)."""
    cfg = _mosang(
        path, grid_scale if grid_scale is not None else 1.0, dynamic if dynamic is not None else 20
    )
    return cfg
