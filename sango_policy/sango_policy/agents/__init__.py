"""Things that choose king moves: the PPO agent and the non-learning baselines."""

from .baselines import AstarAgent, GreedyAgent, RandomAgent, WaypointAgent

__all__ = ["AstarAgent", "GreedyAgent", "RandomAgent", "WaypointAgent"]
