"""The clairvoyant planner (offline analysis, not an agent that could run on a robot).

When people do not see the robot (``people.react_to_robot`` false, the default and the
paper's setting) their trajectories do not depend on what the robot does, so an episode's
people are simulated ahead and the robot's best reply to them is found exactly
(:mod:`sango_policy.lattice_search`). With the personal zones only and no step cost, the least
cost is a lower bound on the personal-zone discomfort of any policy that reaches the goal,
whatever it observes. The group zones, when asked for, are those of DBSCAN clusters of all
people, an approximation of the tracker's groups (which depend on the robot's view, so on the
path); :func:`replay` runs a plan through the real :class:`SangoWorld` and its metrics, so
what a plan achieves is measured, not assumed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sango_grouping import GroupingConfig
from sango_sim.actions import STAY
from sango_sim.config import SimConfig
from sango_sim.simulator import Simulator

from ..agents.protocol import Observation
from ..episode import run_episode
from ..errors import PolicyError
from ..lattice_search import GroupZones, Lattice, search
from ..metrics import EpisodeStats
from ..world import SangoWorld, WorldConfig


@dataclass(frozen=True)
class Plan:
    """The least-cost path of one episode (``actions`` empty and ``cost`` inf if the goal is
    unreachable within the deadline)."""

    seed: int
    cost: float
    actions: tuple[int, ...]

    @property
    def steps(self) -> int:
        return len(self.actions)


def plan(
    sim_cfg: SimConfig,
    seed: int,
    deadline: int | None = None,
    groups: bool = False,
    step_cost: float = 0.0,
    grouping: GroupingConfig | None = None,
) -> Plan:
    """The king moves that reach the goal within ``deadline`` steps (default: the horizon)
    at the least cost, knowing where every person will be. The cost is the personal-zone
    discomfort, plus ``step_cost`` per step, plus with ``groups`` the group-zone discomfort
    of the clusters :class:`GroupZones` finds (an approximation of the tracker's). With
    neither, the least cost is a lower bound on any policy's personal-zone discomfort."""
    if sim_cfg.people.react_to_robot:
        raise PolicyError(
            "people.react_to_robot: the clairvoyant planner needs people who ignore the robot"
        )
    if step_cost < 0:
        raise PolicyError(f"step_cost must be >= 0, got {step_cost}")
    if deadline is not None and deadline < 1:
        raise PolicyError(f"deadline must be >= 1 step, got {deadline}")
    sim = Simulator(sim_cfg, seed=seed)
    tau = sim_cfg.tau if deadline is None else min(deadline, sim_cfg.tau)
    sim.reset(seed)
    lat = Lattice.of(sim)

    def people_at(t: int) -> NDArray[np.float64]:
        sim.step(STAY)  # people move as they would whatever the robot did
        return sim.crowd.pos

    zones = GroupZones(grouping or GroupingConfig()) if groups else None
    cost, actions = search(lat, lat.node_of(sim.agent_xy), people_at, tau, step_cost, zones)
    return Plan(seed, cost, actions)


class ReplayAgent:
    """Plays a fixed action sequence, then stands still."""

    name = "replay"

    def __init__(self, actions: tuple[int, ...]) -> None:
        self.actions = actions
        self._k = 0

    def reset(self, sim: object) -> None:
        self._k = 0

    observation = None

    def act(self, world: SangoWorld, obs: Observation | None = None) -> int:
        a = self.actions[self._k] if self._k < len(self.actions) else STAY
        self._k += 1
        return a


def replay(sim_cfg: SimConfig, p: Plan) -> EpisodeStats:
    """Run a plan through the real world and metrics; the stats of that episode."""
    world = SangoWorld(sim_cfg, WorldConfig(grouping=True), seed=p.seed)
    return run_episode(world, ReplayAgent(p.actions), seed=p.seed).stats
