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
        if len(d):
            nearest, depth, entries, inside, personal, intimate = _personal_space(
                d, self._in_personal
            )
            self.human_dist_sum += nearest
            self.human_dist_n += 1
            self.min_gap_m = min(self.min_gap_m, max(0.0, float(gap.min())))
            self._in_personal = inside
            self.discomfort += depth + entries
            self.discomfort_people += depth + entries
            self.personal += personal
            self.intimate += intimate
        in_zone = {gid for gid, gd in group_dist.items() if gd < GROUP_ZONE_M}
        for gid in in_zone:
            self.discomfort += GROUP_WEIGHT * (1.0 - group_dist[gid] / GROUP_ZONE_M)
        self.discomfort += GROUP_WEIGHT * len(in_zone - self._in_group_zone)
        self._in_group_zone = in_zone
        self.group_intrusion += any(gd < GROUP_SPACE_MARGIN_M for gd in group_dist.values())
        self.group_personal += any(gd < PERSONAL_M for gd in group_dist.values())
        self.group_intimate += any(gd < INTIMATE_M for gd in group_dist.values())
        ttc = time_to_collision(
            np.ascontiguousarray(rel_pos, dtype=np.float64),
            np.ascontiguousarray(rel_vel, dtype=np.float64),
            float(contact_m),
        )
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
