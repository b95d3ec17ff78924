"""The predictive planner as an agent: each step it predicts the people in view at constant
velocity over a short horizon and takes the first move of the least-cost path (receding
horizon), with the rest of the static path to the goal as the cost beyond the horizon."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sango_grouping import GroupingConfig
from sango_sim.actions import STAY
from sango_sim.simulator import Simulator

from ..errors import PolicyError
from ..lattice_search import GroupZones, Lattice, search, search_compiled
from .protocol import Observation

if TYPE_CHECKING:
    from ..world import SangoWorld


_ZONES = GroupingConfig()
"""The clusters whose zones the planner avoids: the grouping node's defaults."""


class PredictiveAgent:
    """A deployable planner (no foresight): each step it predicts the people in view at
    constant velocity for ``horizon`` steps and takes the first move of the least-cost path
    (personal-zone discomfort, ``step_cost`` per step, with ``groups`` the group zones of the
    predicted clusters; beyond the horizon, ``step_cost`` per step length of the static path
    to the goal: a heuristic, which counts a diagonal move as sqrt(2) steps)."""

    name = "predictive"

    def __init__(self, horizon: int = 8, step_cost: float = 0.25, groups: bool = False) -> None:
        if horizon < 1:
            raise PolicyError(f"horizon must be >= 1 step, got {horizon}")
        if not step_cost > 0:  # with no cost per step nothing pulls it towards the goal
            raise PolicyError(f"step_cost must be > 0, got {step_cost}")
        self.horizon, self.step_cost, self.groups = horizon, step_cost, groups
        self._lat: Lattice | None = None

    def reset(self, sim: Simulator) -> None:
        self._lat = None

    observation = None

    def act(self, world: SangoWorld, obs: Observation | None = None) -> int:
        """The first move of the least-cost plan, searched over the window of the episode's
        lattice that ``horizon`` moves can reach (:meth:`Lattice.window`: the same plan as
        over the whole lattice, which is the episode's world, at a fraction of the cost)."""
        sim = world.sim
        if self._lat is None:
            self._lat = Lattice.of(sim)
        lat, start = self._lat.window(self._lat.node_of(sim.agent_xy), self.horizon)
        step_m = sim.config.agent.step_cells * sim.grid.resolution_m
        geo = lat.geodesic_m
        terminal = np.where(np.isfinite(geo), self.step_cost * geo / step_m, np.inf)
        view = sim.last_info.in_view if sim.last_info is not None else np.arange(sim.crowd.n)
        pos = sim.crowd.pos[view].copy()
        vel = sim.crowd.vel[view].copy()
        dt = sim.config.dt_s
        # where the people will be after each step, at constant velocity
        ahead = (np.arange(self.horizon) + 1) * dt
        people = pos[None] + vel[None] * ahead[:, None, None]
        found = search_compiled(
            lat, start, people, self.step_cost, _ZONES if self.groups else None, pos, terminal,
        )  # fmt: skip
        if found is None:  # a case search_compiled declines (too many people): numpy's search
            zones = GroupZones(_ZONES) if self.groups else None
            if zones is not None:
                zones.step(lat.nodes, pos)  # the clusters now, for the entry count
            found = search(
                lat, start, lambda t: people[t], self.horizon, self.step_cost, zones,
                before=pos, terminal=terminal,
            )  # fmt: skip
        actions = found[1]
        return actions[0] if actions else STAY
