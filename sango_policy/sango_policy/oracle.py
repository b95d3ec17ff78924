"""Two planners over the robot's move lattice: a clairvoyant one and a predictive one.

Both search (lattice node, step) pairs with dynamic programming: the robot lives on the
lattice of its own king moves (``step_cells`` cells apart), and the cost of a step is the
discomfort docs/METRICS.md defines (intrusion depth plus +1 per entry into a person's 1.2 m
zone; optionally the group zones, x2) plus a cost per step.

- :func:`plan` is clairvoyant. When people do not see the robot (``people.react_to_robot``
  false, the default and the paper's setting) their trajectories do not depend on what the
  robot does, so an episode's people are simulated ahead and the robot's best reply to them
  is found exactly. With the personal zones only and no step cost, the least cost is a lower
  bound on the personal-zone discomfort of any policy that reaches the goal, whatever it
  observes. The group zones, when asked for, are those of DBSCAN clusters of all people, an
  approximation of the tracker's groups (which depend on the robot's view, so on the path);
  :func:`replay` runs a plan through the real :class:`SangoWorld` and its metrics, so what a
  plan achieves is measured, not assumed.
- :class:`PredictiveAgent` is deployable: each step it predicts the people in view at
  constant velocity over a short horizon and takes the first move of the best path (receding
  horizon), with the rest of the static path to the goal as the cost beyond the horizon.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sango_grouping import GroupingConfig
from sango_grouping.dbscan import dbscan
from sango_grouping.groups import distances_to_hull, groups_from_labels
from sango_sim.actions import KING_MOVES, STAY
from sango_sim.config import SimConfig
from sango_sim.simulator import Simulator
from sango_sim.worlds.grid import FREE

from .agents.protocol import Observation
from .errors import PolicyError
from .metrics import GROUP_WEIGHT, GROUP_ZONE_M, PERSONAL_M, EpisodeStats
from .world import SangoWorld, WorldConfig

_MOVES = [a for a in range(len(KING_MOVES)) if a != STAY] + [STAY]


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


def _lattice(sim: Simulator) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Lattice nodes reachable in principle (every point start + step * (i, j) inside the
    grid) and, per move, the neighbour index of each node (-1 where the move is blocked)."""
    res = sim.grid.resolution_m
    k = sim.config.agent.step_cells
    step = k * res
    sx, sy = sim.agent_xy
    i0, i1 = -int(sx // step), int((sim.grid.width_m - sx) // step)
    j0, j1 = -int(sy // step), int((sim.grid.height_m - sy) // step)
    ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
    nodes = np.stack([sx + step * ii.ravel(), sy + step * jj.ravel()], axis=1)
    w, h = ii.shape
    flat = np.arange(nodes.shape[0]).reshape(w, h)
    nb = np.full((len(_MOVES), nodes.shape[0]), -1, dtype=np.int64)
    for m, a in enumerate(_MOVES):
        d = KING_MOVES[a]
        if a == STAY:
            nb[m] = np.arange(nodes.shape[0])
            continue
        ok = np.ones(nodes.shape[0], dtype=bool)
        for c in range(1, k + 1):  # the simulator refuses a move if any cell on it is not free
            ok &= sim.grid.kind_at(nodes + d * (c * res)) == FREE
        ti, tj = ii.ravel() + d[0], jj.ravel() + d[1]
        inside = (ti >= i0) & (ti <= i1) & (tj >= j0) & (tj <= j1)
        ok &= inside
        nb[m, ok] = flat[ti[ok] - i0, tj[ok] - j0]
    return nodes, nb


class _GroupZones:
    """Per step, the group-zone cost of every lattice node: the DBSCAN clusters of all people
    (the tracker clusters those within ``vicinity_m`` of the robot; near the robot, where
    the zone matters, the two agree), each cluster's 1.5 m zone, and which zone at the step
    before a cluster continues (most shared members), for the entry count."""

    def __init__(self, grouping: GroupingConfig) -> None:
        self.cfg = grouping
        self.prev_members: list[set[int]] = []
        self.prev_inside = np.zeros((0, 0), dtype=bool)

    def step(
        self, nodes: NDArray[np.float64], pos: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """(depth per node, inside (groups, nodes), the matching zone one step before)."""
        labels, core = dbscan(pos, self.cfg.eps_m, self.cfg.min_samples)
        groups = groups_from_labels(pos, labels, core, np.arange(len(pos)), 0.0)
        n = nodes.shape[0]
        if not groups:
            self.prev_members, self.prev_inside = [], np.zeros((0, n), dtype=bool)
            return np.zeros(n), np.zeros((0, n), dtype=bool), np.zeros((0, n), dtype=bool)
        g = np.stack([distances_to_hull(nodes, np.asarray(gr.hull)) for gr in groups])
        inside = g < GROUP_ZONE_M
        depth = GROUP_WEIGHT * np.maximum(0.0, 1.0 - g / GROUP_ZONE_M).sum(axis=0)
        before = np.zeros_like(inside)
        for j, gr in enumerate(groups):
            shared = [len(set(gr.members) & m) for m in self.prev_members]
            if shared and max(shared) > 0:
                before[j] = self.prev_inside[int(np.argmax(shared))]
        self.prev_members = [set(gr.members) for gr in groups]
        self.prev_inside = inside
        return depth, inside, before


@dataclass
class _Lattice:
    """The robot's move lattice of one episode, the goal nodes and, per node, the static
    path distance to the goal."""

    nodes: NDArray[np.float64]
    nb: NDArray[np.int64]
    source: NDArray[np.int64]
    at_goal: NDArray[np.bool_]
    geodesic_m: NDArray[np.float64]

    @classmethod
    def of(cls, sim: Simulator) -> _Lattice:
        nodes, nb = _lattice(sim)
        source = np.full_like(nb, -1)  # source[m, q]: the node that move m takes to q
        for m in range(len(_MOVES)):
            ok = np.nonzero(nb[m] >= 0)[0]
            source[m, nb[m, ok]] = ok
        at_goal = np.hypot(*(nodes - sim.goal_xy).T) <= sim.config.agent.goal_tolerance_m
        geo = np.array([sim.geodesic_to_goal(p) for p in nodes])
        return cls(nodes, nb, source, at_goal, geo)

    def node_of(self, xy: NDArray[np.float64]) -> int:
        return int(np.argmin(np.hypot(*(self.nodes - xy).T)))


def _search(
    lat: _Lattice,
    start: int,
    people_at: Callable[[int], NDArray[np.float64]],
    horizon: int,
    step_cost: float,
    zones: _GroupZones | None,
    before: NDArray[np.float64] | None = None,
    terminal: NDArray[np.float64] | None = None,
) -> tuple[float, tuple[int, ...]]:
    """Least-cost king moves from ``start`` over ``horizon`` steps with people at
    ``people_at(t)`` after step t+1 (``before``: where they are now, for the entry count; None
    counts everyone in reach at the first step as entering, as the metrics do at an
    episode's start). Ends at the first goal node reached, or with ``terminal`` (cost per
    node) after the last step; (inf, ()) when neither is reachable."""
    nodes, nb = lat.nodes, lat.nb
    n_nodes = nodes.shape[0]
    value = np.full(n_nodes, np.inf)
    value[start] = 0.0
    parent = np.full((horizon, n_nodes), -1, dtype=np.int8)
    inside_prev = None  # before the first step: nobody in reach, unless ``before`` says
    if before is not None:
        d0 = np.hypot(
            nodes[None, :, 0] - before[:, None, 0], nodes[None, :, 1] - before[:, None, 1]
        )
        inside_prev = d0 < PERSONAL_M
    best, best_t, best_node = np.inf, -1, -1
    last = -1
    for t in range(horizon):
        pos = people_at(t)
        d = np.hypot(nodes[None, :, 0] - pos[:, None, 0], nodes[None, :, 1] - pos[:, None, 1])
        inside = d < PERSONAL_M
        if inside_prev is None:
            inside_prev = np.zeros_like(inside)
        depth = np.maximum(0.0, 1.0 - d / PERSONAL_M).sum(axis=0) + step_cost
        count = inside.sum(axis=0)
        if zones is not None:
            g_depth, g_in, g_before = zones.step(nodes, pos)
            depth = depth + g_depth
        new = np.full(n_nodes, np.inf)
        for m in range(len(_MOVES)):
            src = np.nonzero((nb[m] >= 0) & np.isfinite(value))[0]
            dst = nb[m, src]
            entries = count[dst] - (inside[:, dst] & inside_prev[:, src]).sum(axis=0)
            if zones is not None:
                entries = entries + GROUP_WEIGHT * (
                    g_in[:, dst].sum(axis=0) - (g_in[:, dst] & g_before[:, src]).sum(axis=0)
                )
            cand = value[src] + depth[dst] + entries
            better = cand < new[dst]  # each move maps nodes one to one: no clashes
            new[dst[better]] = cand[better]
            parent[t, dst[better]] = m
        reach = np.nonzero(lat.at_goal & np.isfinite(new))[0]
        if len(reach) and new[reach].min() < best:
            k = reach[np.argmin(new[reach])]
            best, best_t, best_node = float(new[k]), t, int(k)
        new[lat.at_goal] = np.inf  # the episode ends on reaching the goal
        value, inside_prev, last = new, inside, t
        if not np.isfinite(value).any() or (terminal is None and value.min() >= best):
            break  # costs are >= 0: no later arrival can beat the best one
    if terminal is not None and last == horizon - 1:
        total = value + terminal
        k = int(np.argmin(total))
        if total[k] < best:
            best, best_t, best_node = float(total[k]), last, k
    if best_t < 0:
        return float("inf"), ()
    actions = []
    node = best_node
    for t in range(best_t, -1, -1):
        m = int(parent[t, node])
        actions.append(_MOVES[m])
        node = int(lat.source[m, node])
    if node != start:
        raise AssertionError("clairvoyant plan: backtracking did not end at the start")
    return best, tuple(reversed(actions))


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
    of the clusters :class:`_GroupZones` finds (an approximation of the tracker's). With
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
    lat = _Lattice.of(sim)

    def people_at(t: int) -> NDArray[np.float64]:
        sim.step(STAY)  # people move as they would whatever the robot did
        return sim.crowd.pos

    zones = _GroupZones(grouping or GroupingConfig()) if groups else None
    cost, actions = _search(lat, lat.node_of(sim.agent_xy), people_at, tau, step_cost, zones)
    return Plan(seed, cost, actions)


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
        self._lat: _Lattice | None = None

    def reset(self, sim: Simulator) -> None:
        self._lat = None

    observation = None

    def act(self, world: SangoWorld, obs: Observation | None = None) -> int:
        sim = world.sim
        if self._lat is None:
            self._lat = _Lattice.of(sim)
            step_m = sim.config.agent.step_cells * sim.grid.resolution_m
            geo = self._lat.geodesic_m
            self._terminal = np.where(np.isfinite(geo), self.step_cost * geo / step_m, np.inf)
        lat = self._lat
        view = sim.last_info.in_view if sim.last_info is not None else np.arange(sim.crowd.n)
        pos = sim.crowd.pos[view].copy()
        vel = sim.crowd.vel[view].copy()
        dt = sim.config.dt_s
        zones = _GroupZones(GroupingConfig()) if self.groups else None
        if zones is not None:
            zones.step(lat.nodes, pos)  # the clusters now, for the entry count

        def people_at(t: int) -> NDArray[np.float64]:
            return pos + vel * ((t + 1) * dt)

        _, actions = _search(
            lat,
            lat.node_of(sim.agent_xy),
            people_at,
            self.horizon,
            self.step_cost,
            zones,
            before=pos,
            terminal=self._terminal,
        )
        return actions[0] if actions else STAY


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
    from .episode import run_episode

    world = SangoWorld(sim_cfg, WorldConfig(grouping=True), seed=p.seed)
    return run_episode(world, ReplayAgent(p.actions), seed=p.seed).stats
