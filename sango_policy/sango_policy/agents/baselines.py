"""Non-learning baselines: random, A* (replanning) and waypoint following."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sango_sim.actions import KING_MOVES, STAY
from sango_sim.planning.plan_grid import PlanGrid
from sango_sim.simulator import Simulator
from sango_sim.worlds.grid import FREE

from ..metrics import clear_of_people
from .protocol import Observation

if TYPE_CHECKING:
    from ..world import SangoWorld


def _safe(sim: Simulator, action: int, margin_m: float) -> bool:
    """True when the move is not blocked and lands clear of every person's current disc.

    The cells along the move are looked up as the simulator's move looks them up
    (``first_blocked``: ``agent_xy + move * (k * res)`` in scalar arithmetic, which for a
    move of -1, 0 or 1 cell is exactly ``agent_xy + move * k * res`` on arrays)."""
    res = sim.grid.resolution_m
    step = sim.config.agent.step_cells
    dx, dy = _MOVES[action]
    ax, ay = float(sim.agent_xy[0]), float(sim.agent_xy[1])
    if sim.grid.first_blocked(ax, ay, dx, dy, step) != FREE:
        return False
    hop = step * res
    return bool(
        clear_of_people(
            sim.crowd.pos,
            ax + dx * hop,
            ay + dy * hop,
            sim.config.agent.radius_m,
            sim.crowd.radius_m,
            margin_m,
        )
    )


_MOVES = [(int(dx), int(dy)) for dx, dy in KING_MOVES]
_UNIT_MOVES = KING_MOVES[:8] / np.linalg.norm(KING_MOVES[:8].astype(float), axis=1, keepdims=True)
"""The eight moves' unit vectors (computed once; the same values as per call)."""


def _ranked_moves(sim: Simulator, target: np.ndarray) -> list[int]:
    v = target - sim.agent_xy
    nv = np.linalg.norm(v)
    score = _UNIT_MOVES @ (v / nv) if nv > 0 else np.zeros(8)
    return np.argsort(-score).tolist()  # type: ignore[no-any-return]


class RandomAgent:
    """Uniform random king moves from a seeded generator."""

    name = "random"

    def __init__(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def reset(self, sim: Simulator) -> None:
        pass

    observation = None

    def act(self, world: SangoWorld, obs: Observation | None = None) -> int:
        return int(self.rng.integers(9))


class AstarAgent:
    """Replans every step on the planning grid with the cells around people blocked."""

    name = "astar"

    def __init__(self, margin_m: float = 0.1) -> None:
        self.margin_m = margin_m
        self.plan: PlanGrid | None = None

    def reset(self, sim: Simulator) -> None:
        cell = max(sim.grid.resolution_m, sim.config.agent.step_cells * sim.grid.resolution_m)
        self.plan = PlanGrid(sim.grid, cell, sim.config.agent.clearance_m)

    observation = None

    def act(self, world: SangoWorld, obs: Observation | None = None) -> int:
        sim = world.sim
        if self.plan is None:
            self.reset(sim)
        plan = self.plan
        assert plan is not None
        blocked = np.zeros_like(plan.free)
        reach = sim.crowd.radius_m + sim.config.agent.radius_m + self.margin_m
        for p in sim.crowd.pos:
            if np.hypot(*(p - sim.agent_xy)) > sim.config.lidar.view_range_m:
                continue
            r0, c0 = plan.cell_of(p - reach)
            r1, c1 = plan.cell_of(p + reach)
            blocked[r0 : r1 + 1, c0 : c1 + 1] = True
        path = plan.plan(sim.agent_xy, sim.goal_xy, blocked=blocked)
        if not path:
            path = plan.plan(sim.agent_xy, sim.goal_xy)
        target = path[0] if path else sim.goal_xy
        if path and np.hypot(*(target - sim.agent_xy)) < 0.5 * plan.cell_m and len(path) > 1:
            target = path[1]
        for a in _ranked_moves(sim, target)[:3]:
            if _safe(sim, a, self.margin_m):
                return a
        return STAY


class WaypointAgent:
    """Follows the static path's look-ahead waypoint; takes the best-aligned safe move.

    The demonstrator for the behaviour-cloning warm start of PPO (it sees the simulator, the
    student sees only its observation)."""

    name = "waypoint"

    def __init__(self, margin_m: float = 0.15, lookahead_m: float = 1.0) -> None:
        self.margin_m = margin_m
        self.lookahead_m = lookahead_m

    def reset(self, sim: Simulator) -> None:
        pass

    observation = None

    def act(self, world: SangoWorld, obs: Observation | None = None) -> int:
        sim = world.sim
        target = sim.waypoint(self.lookahead_m)
        for a in _ranked_moves(sim, target)[:3]:
            if _safe(sim, a, self.margin_m):
                return a
        return STAY
