"""Dynamic programming over the robot's move lattice, shared by the two planners.

The search covers (lattice node, step) pairs: the robot lives on the lattice of its own king
moves (``step_cells`` cells apart), and the cost of a step is the discomfort docs/METRICS.md
defines (intrusion depth plus +1 per entry into a person's 1.2 m zone; optionally the group
zones, x2) plus a cost per step. The deployable planner is
:class:`sango_policy.agents.predictive.PredictiveAgent`; the offline, clairvoyant one is
:func:`sango_policy.analysis.clairvoyant.plan`.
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
from sango_sim.simulator import Simulator
from sango_sim.worlds.grid import FREE

from .metrics import GROUP_WEIGHT, GROUP_ZONE_M, PERSONAL_M

_MOVES = [a for a in range(len(KING_MOVES)) if a != STAY] + [STAY]


def lattice_of(
    sim: Simulator,
) -> tuple[NDArray[np.float64], NDArray[np.int64], tuple[int, int]]:
    """Lattice nodes reachable in principle (every point start + step * (i, j) inside the
    grid, in row-major order of (i, j)), per move the neighbour index of each node (-1 where
    the move is blocked), and the lattice's shape (number of i, number of j)."""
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
    return nodes, nb, (w, h)


def _sources(nb: NDArray[np.int64]) -> NDArray[np.int64]:
    """source[m, q]: the node that move m takes to q (-1 if none), for backtracking a plan."""
    source = np.full_like(nb, -1)
    for m in range(nb.shape[0]):
        ok = np.nonzero(nb[m] >= 0)[0]
        source[m, nb[m, ok]] = ok
    return source


class GroupZones:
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
class Lattice:
    """The robot's move lattice of one episode (a rectangle of ``shape`` nodes in row-major
    order of their lattice index), the goal nodes and, per node, the static path distance to
    the goal."""

    nodes: NDArray[np.float64]
    nb: NDArray[np.int64]
    source: NDArray[np.int64]
    at_goal: NDArray[np.bool_]
    geodesic_m: NDArray[np.float64]
    shape: tuple[int, int]

    @classmethod
    def of(cls, sim: Simulator) -> Lattice:
        nodes, nb, shape = lattice_of(sim)
        at_goal = np.hypot(*(nodes - sim.goal_xy).T) <= sim.config.agent.goal_tolerance_m
        geo = np.array([sim.geodesic_to_goal(p) for p in nodes])
        return cls(nodes, nb, _sources(nb), at_goal, geo, shape)

    def window(self, start: int, radius: int) -> tuple[Lattice, int]:
        """The sub-lattice of the nodes within ``radius`` king moves of ``start`` (Chebyshev
        distance of the lattice indices) and the index of ``start`` in it.

        :func:`search` from ``start`` over at most ``radius`` steps gives the same plan on it
        as on the whole lattice, at a fraction of the cost: a king move changes each lattice
        index by at most one, so every node the search can reach, and every move it can
        take, lies in the window (the moves out of it, which only its border nodes have and
        only a search of more steps could take, become blocked); every cost of a step
        depends on its two nodes alone; and the nodes keep their relative order (a row-major
        sub-rectangle of a row-major rectangle), so ties, which ``np.argmin`` breaks towards
        the first node, fall the same way."""
        w, h = self.shape
        si, sj = divmod(start, h)
        rows = np.arange(max(si - radius, 0), min(si + radius, w - 1) + 1)
        cols = np.arange(max(sj - radius, 0), min(sj + radius, h - 1) + 1)
        idx = (rows[:, None] * h + cols[None, :]).ravel()
        local = np.full(self.nodes.shape[0], -1, dtype=np.int64)
        local[idx] = np.arange(idx.size)
        sub = self.nb[:, idx]
        nb = np.where(sub >= 0, local[sub], -1)  # local[-1] reads the last node: mask it
        lat = Lattice(
            self.nodes[idx],
            nb,
            _sources(nb),
            self.at_goal[idx],
            self.geodesic_m[idx],
            (rows.size, cols.size),
        )
        return lat, int(local[start])

    def node_of(self, xy: NDArray[np.float64]) -> int:
        return int(np.argmin(np.hypot(*(self.nodes - xy).T)))


def _kept(
    inside: NDArray[np.bool_], inside_prev: NDArray[np.bool_], src: NDArray[np.int64]
) -> NDArray[np.int64]:
    """Per (move m, node q): how many zones (rows) hold q and held ``src[m, q]`` one step
    before, the zones a step there does not enter anew. Only a node in some zone can have
    any, so the (zones, moves, nodes) gather runs on those alone."""
    kept = np.zeros(src.shape, dtype=np.int64)
    cols = np.nonzero(inside.any(axis=0))[0]
    kept[:, cols] = (inside[:, None, cols] & inside_prev[:, src[:, cols]]).sum(axis=0)
    return kept


def search(
    lat: Lattice,
    start: int,
    people_at: Callable[[int], NDArray[np.float64]],
    horizon: int,
    step_cost: float,
    zones: GroupZones | None,
    before: NDArray[np.float64] | None = None,
    terminal: NDArray[np.float64] | None = None,
) -> tuple[float, tuple[int, ...]]:
    """Least-cost king moves from ``start`` over ``horizon`` steps with people at
    ``people_at(t)`` after step t+1 (``before``: where they are now, for the entry count; None
    counts everyone in reach at the first step as entering, as the metrics do at an
    episode's start). Ends at the first goal node reached, or with ``terminal`` (cost per
    node) after the last step; (inf, ()) when neither is reachable."""
    nodes = lat.nodes
    n_nodes = nodes.shape[0]
    value = np.full(n_nodes, np.inf)
    value[start] = 0.0
    parent = np.full((horizon, n_nodes), -1, dtype=np.int8)
    # All moves at once, by destination: candidate (m, q) comes from source[m, q]; the
    # min over m and its first argmin are what trying the moves in turn and keeping a
    # strictly better candidate gives.
    has_source = lat.source >= 0
    src = np.where(has_source, lat.source, 0)  # 0: any node, for a candidate priced inf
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
        entries = count - _kept(inside, inside_prev, src)
        if zones is not None:
            g_depth, g_in, g_before = zones.step(nodes, pos)
            depth = depth + g_depth
            entries = entries + GROUP_WEIGHT * (g_in.sum(axis=0) - _kept(g_in, g_before, src))
        cand = np.where(has_source, value[src], np.inf) + depth + entries
        move = np.argmin(cand, axis=0)
        new = np.take_along_axis(cand, move[None], axis=0)[0]
        parent[t] = np.where(np.isfinite(new), move, -1)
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
