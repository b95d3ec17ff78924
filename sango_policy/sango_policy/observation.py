"""The observation builder shared by the Gymnasium env and the ROS policy node.

Both call :func:`build_observation` on an :class:`ObservationInput`, so what the policy sees in
training and on the robot is the same function of the same state (no train/deploy skew).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sango_sim.params import param, validate_fields


@dataclass(frozen=True)
class ObservationConfig:
    """Sizes of the observation; changing one changes the spaces (models must match)."""

    k_people: int = param(8, "nearest people in view encoded", low=1, read_only=True)
    k_groups: int = param(3, "nearest groups encoded (SANGO only)", low=1, read_only=True)
    scan_bins: int = param(72, "the scan is min-pooled to this many bins", low=1, read_only=True)
    static_sectors: int = param(
        8, "nearest static obstacle point per sector", low=1, read_only=True
    )
    range_m: float = param(8.0, "normalising range (the LiDAR range)", low=0.0, low_open=True)
    view_range_m: float = param(
        7.0, "people farther than this are not in view", low=0.0, low_open=True
    )
    max_speed_mps: float = param(2.0, "normalising speed for velocities", low=0.0, low_open=True)
    max_group_size: int = param(6, "normalising group size", low=1)
    waypoint_lookahead_m: float = param(
        1.0, "the waypoint lies this far along the static shortest path", low=0.0, low_open=True
    )

    def __post_init__(self) -> None:
        validate_fields(self, "observation.")


@dataclass(frozen=True)
class GroupView:
    """What the observation needs of a group (built from sango_grouping.Group)."""

    centroid: tuple[float, float]
    radius_m: float
    size: int
    nearest_member_m: float


@dataclass(frozen=True)
class ObservationInput:
    """The state one observation is built from (world frame, metres, m/s)."""

    agent_xy: NDArray[np.float64]
    goal_xy: NDArray[np.float64]
    waypoint_xy: NDArray[np.float64]
    world_size_m: tuple[float, float]
    scan: NDArray[np.float64]
    static_scan: NDArray[np.float64]
    scan_angle_min: float
    people_xy: NDArray[np.float64]
    people_vel: NDArray[np.float64]
    groups: Sequence[GroupView]


def observation_space(cfg: ObservationConfig, grouping: bool) -> gym.spaces.Dict:
    """The Dict space; the without-grouping variant has no ``groups`` key."""

    def box(n: int, low: float = -1.0) -> gym.spaces.Box:
        return gym.spaces.Box(low=low, high=1.0, shape=(n,), dtype=np.float32)

    spaces: dict[str, gym.Space[Any]] = {
        "agent": box(2, 0.0),
        "goal": box(3),
        "waypoint": box(2),
        "scan": box(cfg.scan_bins, 0.0),
        "static": box(3 * cfg.static_sectors),
        "people": box(6 * cfg.k_people),
    }
    if grouping:
        spaces["groups"] = box(6 * cfg.k_groups)
    return gym.spaces.Dict(spaces)


def _pool(scan: NDArray[np.float64], bins: int) -> NDArray[np.float64]:
    n = len(scan)
    if n % bins == 0:
        return scan.reshape(bins, n // bins).min(axis=1)
    edges = np.linspace(0, n, bins + 1).astype(int)
    return np.array([scan[a : max(b, a + 1)].min() for a, b in zip(edges[:-1], edges[1:])])


def build_observation(
    inp: ObservationInput, cfg: ObservationConfig, grouping: bool
) -> dict[str, NDArray[np.float32]]:
    """Dict observation, every entry in [-1, 1] (distances and positions in [0, 1]).

    - agent: position / world size
    - goal: (dx, dy) / world diagonal, distance / world diagonal
    - waypoint: vector (/ lookahead) to the point waypoint_lookahead_m along the static path
    - scan: min-pooled LiDAR ranges / range
    - static: per sector, nearest static obstacle point (distance / range, cos, sin)
    - people: nearest k in view: distance / range, cos, sin of bearing, relative velocity / max
      speed, present flag (absent slots are zero)
    - groups (SANGO): nearest k groups: centroid distance, cos, sin, radius, size, nearest member
      distance (distances / range; absent slots zero)
    """
    w, h = inp.world_size_m
    diag = float(np.hypot(w, h))
    a = np.asarray(inp.agent_xy, dtype=float)
    rng = cfg.range_m
    out: dict[str, NDArray[np.float64]] = {}
    out["agent"] = np.array([a[0] / w, a[1] / h])
    g = np.asarray(inp.goal_xy, dtype=float) - a
    out["goal"] = np.array([g[0] / diag, g[1] / diag, np.hypot(*g) / diag])
    wp = np.asarray(inp.waypoint_xy, dtype=float) - a
    wn = float(np.hypot(*wp))
    out["waypoint"] = wp / max(wn, cfg.waypoint_lookahead_m) if wn > 0 else np.zeros(2)
    scan = np.asarray(inp.scan, dtype=float)
    scan = np.where(np.isfinite(scan), scan, rng)  # NaN/inf beams read as nothing in range
    out["scan"] = _pool(np.clip(scan, 0, rng), cfg.scan_bins) / rng
    st = np.asarray(inp.static_scan, dtype=float)
    st = np.minimum(np.where(np.isfinite(st), st, rng), rng)
    n = len(st)
    ns = cfg.static_sectors
    if n % ns == 0:
        blocks = st.reshape(ns, n // ns)
        j = np.argmin(blocks, axis=1) + np.arange(ns) * (n // ns)
    else:
        edges = np.linspace(0, n, ns + 1).astype(int)
        j = np.array(
            [
                lo + int(np.argmin(st[lo : max(hi, lo + 1)]))
                for lo, hi in zip(edges[:-1], edges[1:])
            ]
        )
    ang = inp.scan_angle_min + j * (2 * np.pi / n)
    d = st[j]
    hit = d < rng
    sec = np.stack(
        [
            np.where(hit, d / rng, 1.0),
            np.where(hit, np.cos(ang), 0.0),
            np.where(hit, np.sin(ang), 0.0),
        ],
        axis=1,
    )
    out["static"] = sec.ravel()
    ppl = np.zeros((cfg.k_people, 6))
    pxy = np.asarray(inp.people_xy, dtype=float).reshape(-1, 2)
    pv = np.asarray(inp.people_vel, dtype=float).reshape(-1, 2)
    if len(pxy):
        rel = pxy - a
        dist = np.hypot(rel[:, 0], rel[:, 1])
        ok = np.isfinite(dist) & (dist <= cfg.view_range_m)
        idx = np.nonzero(ok)[0]
        idx = idx[np.argsort(dist[idx], kind="stable")][: cfg.k_people]
        if len(idx):
            d = np.maximum(dist[idx], 1e-9)
            v = pv[idx] if len(pv) == len(pxy) else np.zeros((len(idx), 2))
            v = np.where(np.isfinite(v), v, 0.0) / cfg.max_speed_mps
            k = len(idx)
            ppl[:k, 0] = d / rng
            ppl[:k, 1] = rel[idx, 0] / d
            ppl[:k, 2] = rel[idx, 1] / d
            ppl[:k, 3:5] = v
            ppl[:k, 5] = 1.0
    out["people"] = ppl.ravel()
    if grouping:
        grp = np.zeros((cfg.k_groups, 6))
        views = sorted(inp.groups, key=lambda gv: float(np.hypot(*(np.asarray(gv.centroid) - a))))
        for k, gv in enumerate(views[: cfg.k_groups]):
            rel = np.asarray(gv.centroid, dtype=float) - a
            d = float(np.hypot(*rel))
            c, s = (rel / d) if d > 1e-9 else (0.0, 0.0)
            grp[k] = (
                d / rng,
                c,
                s,
                gv.radius_m / rng,
                gv.size / cfg.max_group_size,
                gv.nearest_member_m / rng,
            )
        out["groups"] = grp.ravel()
    return {k: np.clip(v, -1.0, 1.0).astype(np.float32) for k, v in out.items()}
