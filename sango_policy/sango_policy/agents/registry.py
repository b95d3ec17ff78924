"""Every agent name the command line, the evaluator and the renderer accept, in one place.

A policy argument is a name from :data:`PLANNED` or a path to a PPO model zip.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .baselines import AstarAgent, RandomAgent, WaypointAgent
from .greedy import GreedyAgent


def _predictive(grouping: bool, seed: int) -> Any:
    from .predictive import PredictiveAgent

    return PredictiveAgent(groups=grouping)


PLANNED: dict[str, Callable[[bool, int], Any]] = {
    "random": lambda grouping, seed: RandomAgent(seed),
    "greedy": lambda grouping, seed: GreedyAgent(),
    "astar": lambda grouping, seed: AstarAgent(),
    "waypoint": lambda grouping, seed: WaypointAgent(),
    "predictive": _predictive,
}
"""name -> factory(grouping, seed) of the agents that are not a model file."""


def planned_label(name: str, grouping: bool) -> str:
    """The label results carry for a planned agent."""
    return f"{name} (groups)" if name == "predictive" and grouping else name
