"""Dynamic programming over the robot's move lattice, shared by the two planners.

The search covers (lattice node, step) pairs: the robot lives on the lattice of its own king
moves (``step_cells`` cells apart), and the cost of a step is the discomfort docs/METRICS.md
defines (intrusion depth plus +1 per entry into a person's 1.2 m zone; optionally the group
zones, x2) plus a cost per step. The deployable planner is
:class:`sango_policy.agents.predictive.PredictiveAgent`; the offline, clairvoyant one is
:func:`sango_policy.analysis.clairvoyant.plan`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit, types
from numba.extending import intrinsic
from numpy.typing import NDArray

from sango_grouping import GroupingConfig
from sango_grouping.dbscan import DENSE_MAX_N, dbscan, dense_dbscan
from sango_grouping.groups import distances_to_hull, groups_from_labels
from sango_grouping.kernels import cluster_geometry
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
        geo = sim.goal_path.geodesics_m(nodes)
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
        r0, r1 = max(si - radius, 0), min(si + radius, w - 1) + 1
        c0, c1 = max(sj - radius, 0), min(sj + radius, h - 1) + 1
        idx, nb, source = _window_arrays(self.nb, h, r0, r1, c0, c1)
        lat = Lattice(
            self.nodes[idx],
            nb,
            source,
            self.at_goal[idx],
            self.geodesic_m[idx],
            (r1 - r0, c1 - c0),
        )
        return lat, (si - r0) * (c1 - c0) + (sj - c0)

    def node_of(self, xy: NDArray[np.float64]) -> int:
        """The node nearest ``xy`` (the first of equally near ones)."""
        return int(_nearest(self.nodes, float(xy[0]), float(xy[1])))


@njit(cache=True, nogil=True)
def _window_arrays(
    nb: np.ndarray, h: int, r0: int, r1: int, c0: int, c1: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The window of lattice rows [r0, r1) and columns [c0, c1) of a lattice ``h`` columns
    wide: its nodes' indices in the lattice, row-major; per move its nodes' neighbours in it
    (-1 where blocked or outside); and :func:`_sources` of those."""
    wc = c1 - c0
    n = (r1 - r0) * wc
    idx = np.empty(n, dtype=np.int64)
    for r in range(r0, r1):
        for c in range(c0, c1):
            idx[(r - r0) * wc + c - c0] = r * h + c
    n_moves = nb.shape[0]
    sub = np.full((n_moves, n), -1, dtype=np.int64)
    source = np.full((n_moves, n), -1, dtype=np.int64)
    for m in range(n_moves):
        for q in range(n):
            v = nb[m, idx[q]]
            if v < 0:
                continue
            r, c = v // h, v % h
            if r0 <= r < r1 and c0 <= c < c1:
                sub[m, q] = (r - r0) * wc + c - c0
        for q in range(n):  # as _sources: in node order, a later node's entry kept
            if sub[m, q] >= 0:
                source[m, sub[m, q]] = q
    return idx, sub, source


@njit(cache=True, nogil=True)
def _nearest(nodes: np.ndarray, x: float, y: float) -> int:
    """``np.argmin(np.hypot(*(nodes - (x, y)).T))``: the same hypot and the first minimum;
    a node farther than the best so far along x or y (with a margin for hypot's rounding)
    cannot be nearer nor tie, so its hypot is skipped."""
    best, k = np.inf, 0
    for q in range(nodes.shape[0]):
        dx, dy = nodes[q, 0] - x, nodes[q, 1] - y
        if abs(dx) > best * (1.0 + 1e-9) or abs(dy) > best * (1.0 + 1e-9):
            continue
        d = math.hypot(dx, dy)
        if d < best:
            best, k = d, q
    return k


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
    return best, _backtrack(lat, parent, best_t, best_node, start)


def search_compiled(
    lat: Lattice,
    start: int,
    people: NDArray[np.float64],
    step_cost: float,
    grouping: GroupingConfig | None,
    before: NDArray[np.float64],
    terminal: NDArray[np.float64] | None,
) -> tuple[float, tuple[int, ...]] | None:
    """:func:`search` in one compiled call, for the people's predicted positions known up
    front (``people``: (horizon, n, 2), after each step) and the zones' clusters as
    :class:`GroupZones` finds them (``grouping``; None: no group zones), with ``before``
    their positions now (the group zones' first step is taken there, as the predictive agent
    does). The same cost and moves as :func:`search`, bit for bit, for finite positions
    (tests/policy compare them). None where it cannot promise that:

    - a lattice of one node, whose (people, 1) sums numpy adds pairwise rather than in order;
    - with group zones, more people than DBSCAN's dense pass handles
      (:func:`sango_grouping.dbscan.dbscan` clusters larger inputs with a k-d tree), or a
      numpy whose 2-vector dot rounds neither way :func:`_numpy_dot_fma` knows."""
    groups = grouping is not None
    fma_dot = _numpy_dot_fma() if groups else True
    if lat.nodes.shape[0] < 2 or (groups and (people.shape[1] > DENSE_MAX_N or fma_dot is None)):
        return None
    eps = grouping.eps_m if grouping is not None else 1.0
    min_samples = grouping.min_samples if grouping is not None else 1
    term = np.ascontiguousarray(terminal if terminal is not None else np.zeros(0), dtype=float)
    best, best_t, best_node, parent = _search_kernel(
        lat.nodes, lat.shape[1], lat.source, lat.at_goal, start,
        np.ascontiguousarray(people, dtype=float),
        float(step_cost), groups, float(eps), int(min_samples),
        np.ascontiguousarray(before, dtype=float), term, terminal is not None, bool(fma_dot),
    )  # fmt: skip
    if best_t < 0:
        return float("inf"), ()
    return best, _backtrack(lat, parent, best_t, best_node, start)


def _backtrack(
    lat: Lattice, parent: NDArray[np.int8], best_t: int, best_node: int, start: int
) -> tuple[int, ...]:
    actions = []
    node = best_node
    for t in range(best_t, -1, -1):
        m = int(parent[t, node])
        actions.append(_MOVES[m])
        node = int(lat.source[m, node])
    if node != start:
        raise AssertionError("clairvoyant plan: backtracking did not end at the start")
    return tuple(reversed(actions))


@intrinsic
def _fma(typingctx, a, b, c):  # type: ignore[no-untyped-def]  # numba's intrinsic protocol
    """a * b + c rounded once (LLVM's fma: the CPU's instruction, or libm's where it has none)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.fma(*args)

    return sig, codegen


@njit(cache=True, nogil=True, error_model="numpy")
def _zone_distances(
    nodes: np.ndarray, hull: np.ndarray, cap: float, fma_dot: bool, out: np.ndarray
) -> None:
    """``distances_to_hull(nodes, hull)`` into ``out``, with the same arithmetic in the same
    order (sango_grouping.groups), so the same bits, except that a node farther than ``cap``
    from the hull's bounding box along x or y (so farther than ``cap`` from the hull) gets
    inf instead of its distance, unless that function puts it inside (0): on the line of a
    hull whose points are collinear but whose doubled area rounds to nonzero, every node
    has all its cross products 0, so it counts as inside, however far.

    An edge's squared length there is ``e @ e``, numpy's BLAS ddot; :func:`_numpy_dot_fma`
    tells how it rounds on this machine (``fma_dot``)."""
    k = hull.shape[0]
    n = nodes.shape[0]
    x_lo, x_hi = hull[:, 0].min() - cap, hull[:, 0].max() + cap
    y_lo, y_hi = hull[:, 1].min() - cap, hull[:, 1].max() + cap
    near = np.empty(n, dtype=np.bool_)
    for q in range(n):
        x, y = nodes[q, 0], nodes[q, 1]
        near[q] = x_lo <= x <= x_hi and y_lo <= y <= y_hi
        out[q] = np.inf
    if k == 1:
        for q in range(n):
            if near[q]:
                out[q] = math.hypot(nodes[q, 0] - hull[0, 0], nodes[q, 1] - hull[0, 1])
        return
    pos = np.zeros(n, dtype=np.int64)
    neg = np.zeros(n, dtype=np.int64)
    area2 = 0.0
    for i in range(k):
        ax, ay = hull[i, 0], hull[i, 1]
        j = (i + 1) % k
        bx, by = hull[j, 0], hull[j, 1]
        e0, e1 = bx - ax, by - ay
        area2 += ax * by - bx * ay
        if fma_dot:
            length2: float = _fma(e1, e1, e0 * e0)  # type: ignore[call-arg]  # an intrinsic
        else:
            length2 = e0 * e0 + e1 * e1
        for q in range(n):
            tx, ty = nodes[q, 0] - ax, nodes[q, 1] - ay
            cross = e0 * ty - e1 * tx
            if cross >= 0:
                pos[q] += 1
            if cross <= 0:
                neg[q] += 1
            if not near[q]:
                continue
            along = 0.0
            if length2 > 0:
                along = min(max((tx * e0 + ty * e1) / length2, 0.0), 1.0)
            out[q] = min(out[q], math.hypot(tx - along * e0, ty - along * e1))
    if area2 != 0.0:
        for q in range(n):
            if pos[q] == k or neg[q] == k:
                out[q] = 0.0


@njit(cache=True, nogil=True)
def _fma_dots(e: np.ndarray) -> np.ndarray:
    out = np.empty(e.shape[0])
    for i in range(e.shape[0]):
        out[i] = _fma(e[i, 1], e[i, 1], e[i, 0] * e[i, 0])  # type: ignore[call-arg]
    return out


@functools.cache
def _numpy_dot_fma() -> bool | None:
    """How numpy's ``e @ e`` of a 2-vector rounds here (the BLAS numpy's wheel picked for this
    CPU): True as ``fma(e1, e1, e0 * e0)`` (OpenBLAS's kernels for CPUs with FMA), False as
    ``e0 * e0 + e1 * e1`` rounded twice, None as neither (the compiled search then declines
    group zones). Probed once, on 4,000 random vectors of mixed scales."""
    rng = np.random.default_rng(0)
    e = rng.normal(size=(4000, 2)) * rng.choice([1e-3, 1.0, 1e3], (4000, 1))
    dots = np.array([float(v @ v) for v in e])
    if np.array_equal(dots, _fma_dots(e)):
        return True
    if np.array_equal(dots, e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1]):
        return False
    return None


@njit(cache=True, nogil=True, error_model="numpy")
def _group_zone_step(
    nodes: np.ndarray,
    pos: np.ndarray,
    eps: float,
    min_samples: int,
    prev_labels: np.ndarray,
    prev_inside: np.ndarray,
    depth: np.ndarray,
    fma_dot: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`GroupZones.step`: adds the group zones' depth to ``depth`` (as
    ``depth + g_depth``) and returns (each person's cluster, -1 for none; inside (groups,
    nodes); the matching zone one step before), given the previous step's clusters and
    inside. Cluster c is the group of label c (dense DBSCAN numbers them 0, 1, ... and
    groups_from_labels lists them in that order)."""
    n_nodes = nodes.shape[0]
    labels, _core = dense_dbscan(pos, eps, min_samples)
    n_g = 0
    for p in range(labels.shape[0]):
        n_g = max(n_g, labels[p] + 1)
    inside = np.zeros((n_g, n_nodes), dtype=np.bool_)
    before = np.zeros((n_g, n_nodes), dtype=np.bool_)
    if n_g == 0:
        return labels, inside, before
    _rows, _starts, _c, _r, hull_xy, hull_starts = cluster_geometry(
        pos, labels, np.arange(labels.shape[0])
    )
    g = np.empty((n_g, n_nodes))
    for j in range(n_g):
        # beyond 1.001 zones from its hull a node is outside the zone and 1 - g / zone <= 0
        # adds 0.0 to its depth: its distance is not needed
        _zone_distances(
            nodes, hull_xy[hull_starts[j] : hull_starts[j + 1]], GROUP_ZONE_M * 1.001, fma_dot,
            g[j],
        )  # fmt: skip
    g_depth = np.zeros(n_nodes)
    for j in range(n_g):
        for q in range(n_nodes):
            inside[j, q] = g[j, q] < GROUP_ZONE_M
            g_depth[q] += max(0.0, 1.0 - g[j, q] / GROUP_ZONE_M)
    for q in range(n_nodes):
        depth[q] = depth[q] + GROUP_WEIGHT * g_depth[q]
    n_prev = prev_inside.shape[0]
    if n_prev:
        shared = np.zeros((n_g, n_prev), dtype=np.int64)
        for p in range(labels.shape[0]):
            if labels[p] >= 0 and prev_labels[p] >= 0:
                shared[labels[p], prev_labels[p]] += 1
        for j in range(n_g):
            i_best = 0
            for i in range(1, n_prev):
                if shared[j, i] > shared[j, i_best]:
                    i_best = i
            if shared[j, i_best] > 0:
                before[j] = prev_inside[i_best]
    return labels, inside, before


@njit(cache=True, nogil=True, inline="always")
def _kept_at(inside: np.ndarray, inside_prev: np.ndarray, q: int, s: int) -> int:
    kept = 0
    for r in range(inside.shape[0]):
        if inside[r, q] and inside_prev[r, s]:
            kept += 1
    return kept


@njit(cache=True, nogil=True, error_model="numpy")
def _search_kernel(
    nodes: np.ndarray,
    h: int,
    source: np.ndarray,
    at_goal: np.ndarray,
    start: int,
    people: np.ndarray,
    step_cost: float,
    groups: bool,
    eps: float,
    min_samples: int,
    before: np.ndarray,
    terminal: np.ndarray,
    has_terminal: bool,
    fma_dot: bool,
) -> tuple[float, int, int, np.ndarray]:
    """:func:`search`'s loop (see :func:`search_compiled`) on a lattice of rows ``h`` nodes
    long: returns the best cost, its step (-1 for none), its node and the parent moves.

    After t + 1 steps only the nodes within t + 1 king moves of ``start`` (Chebyshev distance
    of their lattice indices) can have a finite cost; every other node's moves all come from
    nodes of infinite cost, so its cost stays inf and its parent -1 whatever its zones. Step
    t therefore prices only that square of nodes, which is what numpy's search computes there
    too, and leaves the rest at inf."""
    horizon, n_people = people.shape[0], people.shape[1]
    n_nodes = nodes.shape[0]
    w = n_nodes // h
    si, sj = start // h, start % h
    n_moves = source.shape[0]
    value = np.full(n_nodes, np.inf)
    value[start] = 0.0
    new = np.empty(n_nodes)
    parent = np.full((horizon, n_nodes), -1, dtype=np.int8)
    inside_prev = np.zeros((n_people, n_nodes), dtype=np.bool_)
    inside = np.zeros((n_people, n_nodes), dtype=np.bool_)
    reach = PERSONAL_M * 1.001  # farther along x or y: out of the zone (see the loop below)
    for i in range(n_people):
        for q in range(n_nodes):
            dx, dy = nodes[q, 0] - before[i, 0], nodes[q, 1] - before[i, 1]
            if abs(dx) <= reach and abs(dy) <= reach:
                inside_prev[i, q] = math.hypot(dx, dy) < PERSONAL_M
    labels = np.full(n_people, -1, dtype=np.int64)
    g_in = np.zeros((0, n_nodes), dtype=np.bool_)
    if groups:  # the zones' step at the positions now, for the first step's entries
        labels, g_in, _b = _group_zone_step(
            nodes, before, eps, min_samples, labels, g_in, np.zeros(n_nodes), fma_dot
        )
    depth = np.empty(n_nodes)
    count = np.empty(n_nodes, dtype=np.int64)
    g_count = np.zeros(n_nodes, dtype=np.int64)
    # A person farther than this from the nodes' bounding box along x or y is out of every
    # node's zone: inside nowhere, and 1 - d / PERSONAL_M <= 0 adds 0.0 to every depth (no
    # change to a sum of terms >= 0), so such a person is skipped.
    x_lo, x_hi = nodes[:, 0].min(), nodes[:, 0].max()
    y_lo, y_hi = nodes[:, 1].min(), nodes[:, 1].max()
    best, best_t, best_node = np.inf, -1, -1
    last = -1
    for t in range(horizon):
        pos = people[t]
        r_lo, r_hi = max(si - t - 1, 0), min(si + t + 1, w - 1) + 1  # the square of step t
        c_lo, c_hi = max(sj - t - 1, 0), min(sj + t + 1, h - 1) + 1
        depth[:] = 0.0
        count[:] = 0
        for i in range(n_people):  # summed person by person, as numpy sums axis 0
            px, py = pos[i, 0], pos[i, 1]
            if px < x_lo - reach or px > x_hi + reach or py < y_lo - reach or py > y_hi + reach:
                inside[i, :] = False
                continue
            for r in range(r_lo, r_hi):
                for q in range(r * h + c_lo, r * h + c_hi):
                    dx, dy = nodes[q, 0] - px, nodes[q, 1] - py
                    if abs(dx) > reach or abs(dy) > reach:  # out of the zone, as above
                        inside[i, q] = False
                        continue
                    d = math.hypot(dx, dy)
                    inside[i, q] = d < PERSONAL_M
                    depth[q] += max(0.0, 1.0 - d / PERSONAL_M)
                    if inside[i, q]:
                        count[q] += 1
        for q in range(n_nodes):
            depth[q] = depth[q] + step_cost
        g_before = g_in
        if groups:
            labels, g_in, g_before = _group_zone_step(
                nodes, pos, eps, min_samples, labels, g_in, depth, fma_dot
            )
            g_count[:] = 0
            for j in range(g_in.shape[0]):
                for q in range(n_nodes):
                    if g_in[j, q]:
                        g_count[q] += 1
        new[:] = np.inf  # outside the square
        for r in range(r_lo, r_hi):
            for q in range(r * h + c_lo, r * h + c_hi):
                b = np.inf
                mb = 0
                for m in range(n_moves):
                    s = source[m, q]
                    has = s >= 0
                    s = s if has else 0
                    e = count[q]  # the zones q is in, less those held at s one step before
                    if e:
                        e -= _kept_at(inside, inside_prev, q, s)
                    v = value[s] if has else np.inf
                    if groups:
                        eg_n = g_count[q]
                        if eg_n:
                            eg_n -= _kept_at(g_in, g_before, q, s)
                        c = v + depth[q] + (e + GROUP_WEIGHT * eg_n)
                    else:
                        c = v + depth[q] + e
                    if c < b:
                        b, mb = c, m
                new[q] = b
                parent[t, q] = mb if np.isfinite(b) else -1
        k_best, v_best = -1, np.inf
        for q in range(n_nodes):
            if at_goal[q] and np.isfinite(new[q]) and new[q] < v_best:
                k_best, v_best = q, new[q]
        if k_best >= 0 and v_best < best:
            best, best_t, best_node = v_best, t, k_best
        any_finite = False
        v_min = np.inf
        for q in range(n_nodes):
            if at_goal[q]:
                new[q] = np.inf
            value[q] = new[q]
            if np.isfinite(value[q]):
                any_finite = True
            v_min = min(v_min, value[q])
        inside, inside_prev = inside_prev, inside
        last = t
        if not any_finite or (not has_terminal and v_min >= best):
            break
    if has_terminal and last == horizon - 1:
        k_best, v_best = 0, value[0] + terminal[0]
        for q in range(1, n_nodes):
            tot = value[q] + terminal[q]
            if tot < v_best:
                k_best, v_best = q, tot
        if v_best < best:
            best, best_t, best_node = v_best, last, k_best
    return best, best_t, best_node, parent
