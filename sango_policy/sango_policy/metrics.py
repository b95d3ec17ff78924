"""Evaluation metrics, defined once (docs/METRICS.md explains each with its formula).

Units: metres, seconds, steps. "Collision" rates are percentages of steps; success, timeout
and the outcome rates are percentages of episodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

PERSONAL_M = 1.2  # personal space (centre distance), SocNavBench/Hall
INTIMATE_M = 0.45  # intimate space (centre distance)
GROUP_ZONE_M = 1.5  # comfort zone around a group's space
GROUP_WEIGHT = 2.0  # a group's zone counts twice a person's in discomfort
TTC_CAP_S = 10.0  # time to collision beyond this (or never) counts as this
GROUP_SPACE_MARGIN_M = 0.3  # agent closer than this to a group's hull intrudes on the group

METRIC_KEYS = (
    "success_pct",
    "collision_pct",
    "dynamic_collision_pct",
    "wall_obstacle_collision_pct",
    "group_intrusion_pct",
    "timeout_pct",
    "discomfort",
    "min_time_to_collision_s",
    "stalled_time_s",
    "human_distance_m",
    "path_length_steps",
    "total_reward",
    "nav_time_s",
    "path_efficiency",
    "min_human_distance_m",
    "personal_space_time_s",
    "intimate_space_time_s",
    "group_personal_space_time_s",
    "group_intimate_space_time_s",
    "discomfort_people",
    "discomfort_groups",
)


@njit(cache=True, nogil=True)
def time_to_collision(
    rel_pos: NDArray[np.float64], rel_vel: NDArray[np.float64], contact_m: float
) -> float:
    """Smallest t >= 0 with |rel_pos + rel_vel t| <= contact_m (capped at TTC_CAP_S)."""
    n = rel_pos.shape[0]
    c = np.empty(n)
    for i in range(n):
        c[i] = rel_pos[i, 0] ** 2 + rel_pos[i, 1] ** 2 - contact_m**2
        if c[i] <= 0:
            return 0.0
    best = TTC_CAP_S
    for i in range(n):
        px, py = rel_pos[i, 0], rel_pos[i, 1]
        vx, vy = rel_vel[i, 0], rel_vel[i, 1]
        a = vx * vx + vy * vy
        b = 2 * (px * vx + py * vy)
        disc = b * b - 4 * a * c[i]
        if a > 1e-12 and disc >= 0 and b < 0:
            best = min(best, max(0.0, (-b - math.sqrt(disc)) / (2 * a)))
    return best


@njit(cache=True, nogil=True)
def _personal_space(
    d: NDArray[np.float64], prev_inside: NDArray[np.bool_]
) -> tuple[float, float, int, NDArray[np.bool_], bool, bool]:
    """(nearest centre distance, intrusion depth sum, new entries, inside mask, anyone in
    personal space, anyone in intimate space) of one step's centre distances."""
    n = d.shape[0]
    inside = d < PERSONAL_M
    same = prev_inside.shape[0] == n
    nearest = np.inf
    depth = 0.0
    entries = 0
    intimate = False
    for i in range(n):
        nearest = min(nearest, d[i])
        depth += max(0.0, 1.0 - d[i] / PERSONAL_M)
        if inside[i] and not (same and prev_inside[i]):
            entries += 1
        intimate = intimate or d[i] < INTIMATE_M
    return nearest, depth, entries, inside, bool(inside.any()), intimate


@njit(cache=True, nogil=True)
def _block_sum(a: NDArray[np.float64], lo: int, n: int) -> float:
    """numpy's pairwise sum of ``a[lo:lo + n]`` for n <= 128 (one block): fewer than 8 values
    added left to right from -0.0, more in 8 interleaved partial sums and then the rest."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = lo + 8
    end = lo + n - n % 8
    while i < end:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for j in range(i, lo + n):
        res += a[j]
    return res


@njit(cache=True, nogil=True)
def _pairwise_sum(a: NDArray[np.float64], n: int) -> float:
    """numpy's pairwise sum of ``a[:n]``, the order ``np.sum`` adds a float64 vector in:
    blocks of <= 128 (:func:`_block_sum`), a longer run as the sum of its two halves (the
    first a multiple of 8), each summed the same way. numpy recurses; this walks the same
    tree with an explicit stack (a cached numba kernel must not call itself)."""
    if n <= 128:
        return _block_sum(a, 0, n)
    depth = 64  # halving n <= 2**63 takes fewer levels
    los = np.empty(depth, dtype=np.int64)
    ns = np.empty(depth, dtype=np.int64)
    stage = np.empty(depth, dtype=np.int64)  # 0: not split yet, 1: left half running, 2: right
    left = np.empty(depth)  # the left half's sum, while the right half runs
    top = 0
    los[0], ns[0], stage[0] = 0, n, 0
    while True:
        m = ns[top]
        half = m // 2
        half -= half % 8
        if m > 128 and stage[top] == 0:
            stage[top] = 1
            top += 1
            los[top], ns[top], stage[top] = los[top - 1], half, 0
            continue
        v = _block_sum(a, los[top], m)
        top -= 1
        while top >= 0:  # hand the finished sum v up the tree
            if stage[top] == 1:
                left[top] = v
                stage[top] = 2
                m = ns[top]
                half = m // 2
                half -= half % 8
                los[top + 1], ns[top + 1], stage[top + 1] = los[top] + half, m - half, 0
                top += 1
                break
            v = left[top] + v
            top -= 1
        if top < 0:
            return v


@njit(cache=True, nogil=True)
def np_sum(a: NDArray[np.float64], n: int) -> float:
    """``float(np.sum(a[:n]))`` of a float64 vector, bit for bit: the reduction starts from
    0.0 and adds the pairwise sum (a plain loop would round differently from 8 values on)."""
    return 0.0 + _pairwise_sum(a, n)


@njit(cache=True, nogil=True, error_model="numpy")
def reward_person_sums(
    d: NDArray[np.float64],
    group_d: NDArray[np.float64],
    core: NDArray[np.bool_],
    boundary: NDArray[np.bool_],
    grouping: bool,
    contact_m: float,
    eta2_m: float,
    eta3_m: float,
    person_scale: float,
    personal_zone_m: float,
    group_zone_m: float,
) -> tuple[int, int, int, float, int, float, float]:
    """The per-person counts and sums of :func:`sango_policy.reward.compute_reward` in one
    pass, each equal bit for bit to the numpy expression the reward defines it by:
    (people touching, core members touching, people in (contact, eta2), their
    ``sum(person_scale / d)``, boundary members in (contact, eta3), the personal-zone depth
    sum ``sum(max(0, 1 - d / personal_zone_m))``, the group-zone depth sum over ``group_d``).
    ``core`` / ``boundary`` are read only with ``grouping``. Here with the other cached
    kernels (sango_tools.warmup lists the modules that hold them)."""
    n = d.shape[0]
    near = np.empty(n)
    depth = np.empty(n)
    n_touch = n_core = n_near = n_group = 0
    for i in range(n):
        di = d[i]
        if di <= contact_m:
            n_touch += 1
            if grouping and core[i]:
                n_core += 1
        if di > contact_m and di < eta2_m:
            near[n_near] = person_scale / di
            n_near += 1
        if grouping and boundary[i] and di > contact_m and di < eta3_m:
            n_group += 1
        v = 1.0 - di / personal_zone_m
        depth[i] = 0.0 if v <= 0.0 else v  # np.maximum(0.0, v), NaN included
    k = group_d.shape[0]
    gdepth = np.empty(k)
    for j in range(k):
        v = 1.0 - group_d[j] / group_zone_m
        gdepth[j] = 0.0 if v <= 0.0 else v
    return (
        n_touch,
        n_core,
        n_near,
        np_sum(near, n_near),
        n_group,
        np_sum(depth, n),
        np_sum(gdepth, k),
    )


@njit(cache=True, nogil=True)
def _step_measures(
    d: NDArray[np.float64],
    gap: NDArray[np.float64],
    prev_inside: NDArray[np.bool_],
    rel_pos: NDArray[np.float64],
    rel_vel: NDArray[np.float64],
    contact_m: float,
) -> tuple[float, float, int, NDArray[np.bool_], bool, bool, float, float]:
    """One step's per-person measures in one call: :func:`_personal_space` of ``d``, the
    smallest ``gap`` (NaN when a gap is NaN, as ``gap.min()``; inf for none) and
    :func:`time_to_collision`."""
    nearest, depth, entries, inside, personal, intimate = _personal_space(d, prev_inside)
    smallest = np.inf
    for g in gap:
        if g < smallest or g != g:
            smallest = g
            if g != g:
                break
    ttc = time_to_collision(rel_pos, rel_vel, contact_m)
    return nearest, depth, entries, inside, personal, intimate, smallest, ttc


@njit(cache=True, nogil=True)
def person_distances(people_xy: NDArray[np.float64], ax: float, ay: float) -> NDArray[np.float64]:
    """Centre distance from the robot at (ax, ay) to every row of ``people_xy``: the values
    of ``np.hypot(*(people_xy - (ax, ay)).T)`` (the same libm hypot) without its temporaries
    (:func:`sango_policy.world.group_views`; here with the other cached kernels)."""
    n = people_xy.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = np.hypot(people_xy[i, 0] - ax, people_xy[i, 1] - ay)
    return out


@njit(cache=True, nogil=True)
def clear_of_people(
    people_xy: NDArray[np.float64],
    px: float,
    py: float,
    agent_m: float,
    person_m: float,
    margin_m: float,
) -> bool:
    """Whether a robot disc at (px, py) keeps more than ``margin_m`` from every person's disc:
    ``gap.min() > margin_m`` for ``gap = np.hypot(*(people_xy - (px, py)).T) - agent_m -
    person_m``, true with no people, false at a NaN (the baselines' move check,
    :func:`sango_policy.agents.baselines._safe`, without the temporaries)."""
    for i in range(people_xy.shape[0]):
        gap = np.hypot(people_xy[i, 0] - px, people_xy[i, 1] - py) - agent_m - person_m
        if not gap > margin_m:
            return False
    return True


@njit(cache=True, nogil=True, boundscheck=True)
def step_geometry(
    gap: NDArray[np.float64],
    contact_m: float,
    before: NDArray[np.float64],
    after: NDArray[np.float64],
    people_xy: NDArray[np.float64],
    people_vel: NDArray[np.float64],
    view: NDArray[np.int64],
    agent_vel: NDArray[np.float64],
) -> tuple[NDArray[np.float64], float, NDArray[np.float64], NDArray[np.float64]]:
    """What a step's reward and :meth:`EpisodeStats.add` take from the simulator, in one
    call and with numpy's arithmetic: (``gap + contact_m``, the move's length
    ``np.hypot(*(after - before))``, ``people_xy[view] - after``, ``people_vel[view] -
    agent_vel``) for the robot moved from ``before`` to ``after`` (used by
    :meth:`sango_policy.world.EpisodeMeter.step`)."""
    n = gap.shape[0]
    centre = np.empty(n)
    for i in range(n):
        centre[i] = gap[i] + contact_m
    moved = np.hypot(after[0] - before[0], after[1] - before[1])
    k = view.shape[0]
    rel_pos = np.empty((k, 2))
    rel_vel = np.empty((k, 2))
    for j in range(k):
        i = view[j]
        rel_pos[j, 0] = people_xy[i, 0] - after[0]
        rel_pos[j, 1] = people_xy[i, 1] - after[1]
        rel_vel[j, 0] = people_vel[i, 0] - agent_vel[0]
        rel_vel[j, 1] = people_vel[i, 1] - agent_vel[1]
    return centre, moved, rel_pos, rel_vel


@dataclass
class EpisodeStats:
    """Running sums over one episode."""

    steps: int = 0
    dt_s: float = 1.0
    ret: float = 0.0
    coll_any: int = 0
    coll_dyn: int = 0
    coll_static: int = 0
    group_intrusion: int = 0
    discomfort: float = 0.0
    discomfort_people: float = 0.0  # the personal-zone part of discomfort
    min_ttc_s: float = TTC_CAP_S
    stalled: int = 0
    human_dist_sum: float = 0.0
    human_dist_n: int = 0
    min_gap_m: float = float("inf")
    personal: int = 0
    intimate: int = 0
    group_personal: int = 0
    group_intimate: int = 0
    travelled_m: float = 0.0
    shortest_m: float = 0.0
    outcome: str = ""
    _in_personal: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    _in_group_zone: set[int] = field(default_factory=set)

    def add(
        self,
        *,
        reward: float,
        collision: str,
        moved_m: float,
        centre_dist: NDArray[np.float64],
        gap: NDArray[np.float64],
        rel_pos: NDArray[np.float64],
        rel_vel: NDArray[np.float64],
        contact_m: float,
        group_dist: dict[int, float],
    ) -> None:
        """One step. ``group_dist``: group id -> agent distance to the group's space (0 inside)."""
        self.steps += 1
        self.ret += reward
        self.coll_any += collision != "none"
        self.coll_dyn += collision == "dynamic"
        self.coll_static += collision in ("static", "boundary")
        self.stalled += moved_m <= 1e-9
        self.travelled_m += moved_m
        d = np.ascontiguousarray(centre_dist, dtype=np.float64)
        nearest, depth, entries, inside, personal, intimate, smallest, ttc = _step_measures(
            d,
            np.ascontiguousarray(gap, dtype=np.float64),
            self._in_personal,
            np.ascontiguousarray(rel_pos, dtype=np.float64),
            np.ascontiguousarray(rel_vel, dtype=np.float64),
            float(contact_m),
        )
        if len(d):
            self.human_dist_sum += nearest
            self.human_dist_n += 1
            self.min_gap_m = min(self.min_gap_m, max(0.0, smallest))
            self._in_personal = inside
            self.discomfort += depth + entries
            self.discomfort_people += depth + entries
            self.personal += personal
            self.intimate += intimate
        if group_dist or self._in_group_zone:
            # (With neither, every group term below adds 0 and the zone set stays empty.)
            in_zone = {gid for gid, gd in group_dist.items() if gd < GROUP_ZONE_M}
            for gid in in_zone:
                self.discomfort += GROUP_WEIGHT * (1.0 - group_dist[gid] / GROUP_ZONE_M)
            self.discomfort += GROUP_WEIGHT * len(in_zone - self._in_group_zone)
            self._in_group_zone = in_zone
        if group_dist:
            # any(gd < limit) for each limit, from the nearest group: min skips NaN unless the
            # first value is NaN (then no comparison holds for it, and each limit asks all).
            nearest_group = float(min(group_dist.values()))
            if nearest_group == nearest_group:
                self.group_intrusion += nearest_group < GROUP_SPACE_MARGIN_M
                self.group_personal += nearest_group < PERSONAL_M
                self.group_intimate += nearest_group < INTIMATE_M
            else:
                vals = group_dist.values()
                self.group_intrusion += any(gd < GROUP_SPACE_MARGIN_M for gd in vals)
                self.group_personal += any(gd < PERSONAL_M for gd in vals)
                self.group_intimate += any(gd < INTIMATE_M for gd in vals)
        self.min_ttc_s = min(self.min_ttc_s, ttc)


def summarise(episodes: list[EpisodeStats]) -> dict[str, float]:
    """The metrics dict of docs/METRICS.md (plus the group space times), all floats."""
    n = len(episodes)
    if n == 0:
        return {k: 0.0 for k in METRIC_KEYS}
    steps = sum(e.steps for e in episodes) or 1
    succ = [e for e in episodes if e.outcome == "goal"]

    def mean(xs: list[float]) -> float:
        return float(np.mean(xs)) if xs else 0.0

    return {
        "success_pct": 100.0 * len(succ) / n,
        "collision_pct": 100.0 * sum(e.coll_any for e in episodes) / steps,
        "dynamic_collision_pct": 100.0 * sum(e.coll_dyn for e in episodes) / steps,
        "wall_obstacle_collision_pct": 100.0 * sum(e.coll_static for e in episodes) / steps,
        "group_intrusion_pct": 100.0 * sum(e.group_intrusion for e in episodes) / steps,
        "timeout_pct": 100.0 * sum(e.outcome == "timeout" for e in episodes) / n,
        "discomfort": mean([e.discomfort for e in episodes]),
        "min_time_to_collision_s": mean([e.min_ttc_s for e in episodes]),
        "stalled_time_s": mean([e.stalled * e.dt_s for e in episodes]),
        "human_distance_m": mean(
            [e.human_dist_sum / e.human_dist_n for e in episodes if e.human_dist_n]
        ),
        "path_length_steps": mean([float(e.steps) for e in episodes]),
        "total_reward": mean([e.ret for e in episodes]),
        "nav_time_s": mean([e.steps * e.dt_s for e in episodes]),
        "path_efficiency": mean(
            [
                min(1.0, e.shortest_m / e.travelled_m)
                if e.outcome == "goal" and e.travelled_m > 0
                else 0.0
                for e in episodes
            ]
        ),
        "min_human_distance_m": mean([e.min_gap_m for e in episodes if np.isfinite(e.min_gap_m)]),
        "personal_space_time_s": mean([e.personal * e.dt_s for e in episodes]),
        "intimate_space_time_s": mean([e.intimate * e.dt_s for e in episodes]),
        "group_personal_space_time_s": mean([e.group_personal * e.dt_s for e in episodes]),
        "group_intimate_space_time_s": mean([e.group_intimate * e.dt_s for e in episodes]),
        "discomfort_people": mean([e.discomfort_people for e in episodes]),
        "discomfort_groups": mean([e.discomfort - e.discomfort_people for e in episodes]),
    }
