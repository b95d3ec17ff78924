"""The observation builder shared by the Gymnasium env and the ROS policy node.

Both reach the same compiled builder (:func:`observe_packed`), so what the policy sees in
training and on the robot is the same function of the same state (no train/deploy skew): the
ROS node through :func:`build_observation` on an :class:`ObservationInput`, the simulator's
worlds (the envs, evaluation, the demonstrations) packed straight from their state by
:func:`sango_policy.world.world_observation_rows`, whose rows tests hold equal, bit for bit,
to those of the :class:`ObservationInput` route.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from numba import njit
from numpy.typing import NDArray

from sango_sim.actions import KING_MOVES, N_ACTIONS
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
    move_features: bool = param(
        False,
        "add 'moves': each king move's predicted personal-zone (and group-zone) intrusion",
        read_only=True,
    )
    relative_velocity: bool = param(
        True,
        "people's velocities relative to the robot's, plus a 'motion' entry with the robot's "
        "own velocity (false: world-frame velocities and no 'motion', as models before it)",
        read_only=True,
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
    step_m: float = 0.0
    """Length (m) of an axis-aligned king move (diagonals are sqrt(2) times longer); the
    ``moves`` entry needs it and ``dt_s``."""
    dt_s: float = 0.0
    """Seconds per step."""
    agent_vel: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    """The robot's velocity (m/s): its last move / dt (the simulator), odometry's twist (ROS)."""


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
    if cfg.relative_velocity:
        spaces["motion"] = box(2)
    if cfg.move_features:
        spaces["moves"] = box(N_MOVES * (2 if grouping else 1), 0.0)
    return gym.spaces.Dict(spaces)


N_MOVES = N_ACTIONS
MOVE_HORIZON_STEPS = 2
"""The ``moves`` entry looks this many steps ahead (the move repeated, people at constant
velocity)."""
PERSONAL_ZONE_M = 1.2  # the metrics' personal zone (centre distance)
GROUP_ZONE_M = 1.5  # the metrics' comfort zone around a group's space


@njit(cache=True, nogil=True)
def _move_features(
    ax: float,
    ay: float,
    deltas: NDArray[np.float64],
    step_m: float,
    dt_s: float,
    people_xy: NDArray[np.float64],
    people_vel: NDArray[np.float64],
    discs: NDArray[np.float64],
    horizon: int,
    grouping: bool,
) -> NDArray[np.float64]:
    """Per king move, the largest over the next ``horizon`` steps of the predicted intrusion
    into people's personal zones, sum_i max(0, 1 - d_i / 1.2), and (grouping) into groups'
    zones, sum_j max(0, 1 - g_j / 1.5) with g_j the distance to group j's disc (centroid,
    radius; held still). The robot repeats the move and ignores walls; people keep their
    velocity. Halved and clipped to 1 by the caller's clip (0 = nobody near)."""
    nm = deltas.shape[0]
    out = np.zeros(nm * (2 if grouping else 1))
    n = people_xy.shape[0]
    has_vel = people_vel.shape[0] == n  # else held still, as in the people entry
    for a in range(nm):
        for h in range(1, horizon + 1):
            rx = ax + deltas[a, 0] * step_m * h
            ry = ay + deltas[a, 1] * step_m * h
            pers = 0.0
            for i in range(n):
                vx = vy = 0.0
                if has_vel:
                    vx = people_vel[i, 0] if math.isfinite(people_vel[i, 0]) else 0.0
                    vy = people_vel[i, 1] if math.isfinite(people_vel[i, 1]) else 0.0
                d = math.hypot(
                    people_xy[i, 0] + vx * dt_s * h - rx, people_xy[i, 1] + vy * dt_s * h - ry
                )
                if d < PERSONAL_ZONE_M:
                    pers += 1.0 - d / PERSONAL_ZONE_M
            out[a] = max(out[a], 0.5 * pers)
            if grouping:
                grp = 0.0
                for j in range(discs.shape[0]):
                    g = max(0.0, math.hypot(discs[j, 0] - rx, discs[j, 1] - ry) - discs[j, 2])
                    if g < GROUP_ZONE_M:
                        grp += 1.0 - g / GROUP_ZONE_M
                out[nm + a] = max(out[nm + a], 0.5 * grp)
    return out


KING_DELTAS = np.ascontiguousarray(KING_MOVES, dtype=np.float64)
"""The nine moves' unit-cell (dx, dy), in action order."""


@njit(cache=True, nogil=True)
def _block_edges(n: int, blocks: int) -> NDArray[np.int64]:
    return np.linspace(0, n, blocks + 1).astype(np.int64)


@njit(cache=True, nogil=True)
def _sensor_features(
    scan: NDArray[np.float64],
    static_scan: NDArray[np.float64],
    angle_min: float,
    ax: float,
    ay: float,
    people_xy: NDArray[np.float64],
    people_vel: NDArray[np.float64],
    range_m: float,
    view_range_m: float,
    max_speed: float,
    scan_bins: int,
    sectors: int,
    k_people: int,
    avx: float,
    avy: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(scan, static, people) entries of the observation, unclipped (see build_observation);
    people's velocities are taken relative to (avx, avy) (zeros: world frame)."""
    n = scan.shape[0]
    edges = _block_edges(n, scan_bins)
    pooled = np.empty(scan_bins)
    for b in range(scan_bins):
        lo = edges[b]
        hi = max(edges[b + 1], lo + 1)
        m = np.inf
        for i in range(lo, hi):
            v = scan[i] if math.isfinite(scan[i]) else range_m  # NaN/inf: nothing in range
            m = min(m, min(max(v, 0.0), range_m))
        pooled[b] = m / range_m
    ns = static_scan.shape[0]
    edges = _block_edges(ns, sectors)
    static = np.zeros(3 * sectors)
    for b in range(sectors):
        lo = edges[b]
        hi = max(edges[b + 1], lo + 1)
        best = np.inf
        j = lo
        for i in range(lo, hi):
            v = static_scan[i] if math.isfinite(static_scan[i]) else range_m
            v = min(v, range_m)
            if v < best:
                best = v
                j = i
        if best < range_m:
            ang = angle_min + j * (2 * np.pi / ns)
            static[3 * b] = best / range_m
            static[3 * b + 1] = math.cos(ang)
            static[3 * b + 2] = math.sin(ang)
        else:
            static[3 * b] = 1.0
    people = np.zeros(6 * k_people)
    npl = people_xy.shape[0]
    dist = np.empty(npl)
    for i in range(npl):
        dist[i] = math.hypot(people_xy[i, 0] - ax, people_xy[i, 1] - ay)
    order = np.argsort(dist, kind="mergesort")  # stable: ties keep row order
    k = 0
    has_vel = people_vel.shape[0] == npl
    for i in order:
        if k == k_people:
            break
        d = dist[i]
        if not (math.isfinite(d) and d <= view_range_m):
            continue
        dd = max(d, 1e-9)
        people[6 * k] = d / range_m
        people[6 * k + 1] = (people_xy[i, 0] - ax) / dd
        people[6 * k + 2] = (people_xy[i, 1] - ay) / dd
        if has_vel:
            for c in range(2):
                v = people_vel[i, c]
                v = (v if math.isfinite(v) else 0.0) - (avx if c == 0 else avy)
                people[6 * k + 3 + c] = v / max_speed
        people[6 * k + 5] = 1.0
        k += 1
    return pooled, static, people


@njit(cache=True, nogil=True)
def _goal_features(
    ax: float,
    ay: float,
    gx: float,
    gy: float,
    wx: float,
    wy: float,
    width: float,
    height: float,
    lookahead: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(agent, goal, waypoint) entries, unclipped (see build_observation)."""
    diag = math.hypot(width, height)
    agent = np.array([ax / width, ay / height])
    dx, dy = gx - ax, gy - ay
    goal = np.array([dx / diag, dy / diag, math.hypot(dx, dy) / diag])
    px, py = wx - ax, wy - ay
    wn = math.hypot(px, py)
    waypoint = np.zeros(2)
    if wn > 0:
        scale = max(wn, lookahead)
        waypoint[0] = px / scale
        waypoint[1] = py / scale
    return agent, goal, waypoint


@njit(cache=True, nogil=True)
def _group_features(
    ax: float, ay: float, views: NDArray[np.float64], range_m: float, max_size: float, k: int
) -> NDArray[np.float64]:
    """Nearest ``k`` groups of ``views`` rows (cx, cy, radius, size, nearest member),
    unclipped; ties in distance keep the rows' order."""
    n = views.shape[0]
    dist = np.empty(n)
    for i in range(n):
        dist[i] = math.hypot(views[i, 0] - ax, views[i, 1] - ay)
    out = np.zeros(6 * k)
    order = np.argsort(dist, kind="mergesort")
    for j in range(min(k, n)):
        i = order[j]
        d = dist[i]
        c = s = 0.0
        if d > 1e-9:
            c = (views[i, 0] - ax) / d
            s = (views[i, 1] - ay) / d
        out[6 * j] = d / range_m
        out[6 * j + 1] = c
        out[6 * j + 2] = s
        out[6 * j + 3] = views[i, 2] / range_m
        out[6 * j + 4] = views[i, 3] / max_size
        out[6 * j + 5] = views[i, 4] / range_m
    return out


@functools.lru_cache(maxsize=64)
def observation_layout(cfg: ObservationConfig, grouping: bool) -> dict[str, tuple[int, int]]:
    """Each entry's (start, stop) columns in the rows :func:`build_observations` fills, in
    the order the builder writes them."""
    sizes = {
        "agent": 2,
        "goal": 3,
        "waypoint": 2,
        "scan": cfg.scan_bins,
        "static": 3 * cfg.static_sectors,
        "people": 6 * cfg.k_people,
    }
    if grouping:
        sizes["groups"] = 6 * cfg.k_groups
    if cfg.relative_velocity:
        sizes["motion"] = 2
    if cfg.move_features:
        sizes["moves"] = N_MOVES * (2 if grouping else 1)
    out, a = {}, 0
    for k, n in sizes.items():
        out[k] = (a, a + n)
        a += n
    return out


@njit(cache=True, nogil=True)
def _put(row: NDArray[np.float32], a: int, v: NDArray[np.float64]) -> int:
    """``row[a:a+len(v)] = clip(v, -1, 1)`` as float32 (NaN stays NaN); the next column."""
    for i in range(v.shape[0]):
        x = v[i]
        row[a + i] = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    return a + v.shape[0]


@njit(cache=True, nogil=True)
def _observe_batch(
    out: NDArray[np.float32],
    states: NDArray[np.float64],
    scans: NDArray[np.float64],
    scan_off: NDArray[np.int64],
    static_scans: NDArray[np.float64],
    static_off: NDArray[np.int64],
    people_xy: NDArray[np.float64],
    people_off: NDArray[np.int64],
    people_vel: NDArray[np.float64],
    vel_off: NDArray[np.int64],
    views: NDArray[np.float64],
    views_off: NDArray[np.int64],
    deltas: NDArray[np.float64],
    range_m: float,
    view_range_m: float,
    max_speed: float,
    lookahead: float,
    max_group_size: float,
    scan_bins: int,
    sectors: int,
    k_people: int,
    k_groups: int,
    grouping: bool,
    relative: bool,
    moves: bool,
) -> None:
    """Row ``e`` of ``out``: the observation of state ``e`` (``states`` columns: agent x, y,
    goal x, y, waypoint x, y, world width, height, scan angle_min, step_m, dt_s, agent vx, vy;
    the ragged inputs are concatenated, state ``e`` owning rows ``off[e]:off[e+1]``)."""
    for e in range(out.shape[0]):
        s = states[e]
        ax, ay = s[0], s[1]
        row = out[e]
        agent, goal, waypoint = _goal_features(
            ax, ay, s[2], s[3], s[4], s[5], s[6], s[7], lookahead
        )
        pxy = people_xy[people_off[e] : people_off[e + 1]]
        pv = people_vel[vel_off[e] : vel_off[e + 1]]
        avx, avy = (s[11], s[12]) if relative else (0.0, 0.0)
        scan, static, people = _sensor_features(
            scans[scan_off[e] : scan_off[e + 1]],
            static_scans[static_off[e] : static_off[e + 1]],
            s[8],
            ax,
            ay,
            pxy,
            pv,
            range_m,
            view_range_m,
            max_speed,
            scan_bins,
            sectors,
            k_people,
            avx,
            avy,
        )
        a = _put(row, 0, agent)
        a = _put(row, a, goal)
        a = _put(row, a, waypoint)
        a = _put(row, a, scan)
        a = _put(row, a, static)
        a = _put(row, a, people)
        v = views[views_off[e] : views_off[e + 1]]
        if grouping:
            a = _put(row, a, _group_features(ax, ay, v, range_m, max_group_size, k_groups))
        if relative:
            a = _put(row, a, np.array([s[11] / max_speed, s[12] / max_speed]))
        if moves:
            discs = np.ascontiguousarray(v[:, :3])
            _put(
                row,
                a,
                _move_features(
                    ax, ay, deltas, s[9], s[10], pxy, pv, discs, MOVE_HORIZON_STEPS, grouping
                ),
            )


NO_VIEWS = np.zeros((0, 5))
"""The group views of a state without any (or of an observation that reads none)."""


def ragged(parts: list[NDArray[np.float64]]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The ``parts`` (float64 arrays of equal trailing shape) stacked, and each one's row
    offsets."""
    off = np.zeros(len(parts) + 1, dtype=np.int64)
    a = 0
    for i, p in enumerate(parts):
        a += len(p)
        off[i + 1] = a
    flat = parts[0] if len(parts) == 1 else np.concatenate(parts)
    return np.ascontiguousarray(flat, dtype=np.float64), off


def build_observations(
    inputs: Sequence[ObservationInput], cfg: ObservationConfig, grouping: bool
) -> dict[str, NDArray[np.float32]]:
    """The observations of many states at once: each entry is an ``(len(inputs), size)``
    array whose row ``e`` is the observation of ``inputs[e]``, built by one compiled call over
    all of them (the vectorised env observes all its envs with it). The entries are column
    slices of :func:`observation_rows`, in :func:`observation_layout`."""
    out = observation_rows(inputs, cfg, grouping)
    return {k: out[:, a:b] for k, (a, b) in observation_layout(cfg, grouping).items()}


def observation_rows(
    inputs: Sequence[ObservationInput], cfg: ObservationConfig, grouping: bool
) -> NDArray[np.float32]:
    """:func:`build_observations` as one ``(len(inputs), columns)`` float32 array, entry
    ``k`` in the columns ``observation_layout(cfg, grouping)[k]``."""
    n = len(inputs)
    states = np.empty((n, 13))
    scans, statics, pxy, pv, views = [], [], [], [], []
    for e, inp in enumerate(inputs):
        for name in ("scan", "static_scan"):
            if np.size(getattr(inp, name)) == 0:
                raise ValueError(f"observation input: {name} is empty (a scan needs >= 1 beam)")
        if cfg.move_features and not (inp.step_m > 0 and inp.dt_s > 0):
            raise ValueError(
                "observation input: move_features needs step_m > 0 and dt_s > 0, got "
                f"{inp.step_m!r} and {inp.dt_s!r}"
            )
        s = states[e]
        s[0:2] = np.asarray(inp.agent_xy, dtype=float).reshape(2)
        s[2:4] = np.asarray(inp.goal_xy, dtype=float).reshape(2)
        s[4:6] = np.asarray(inp.waypoint_xy, dtype=float).reshape(2)
        s[6], s[7] = inp.world_size_m
        s[8], s[9], s[10] = inp.scan_angle_min, inp.step_m, inp.dt_s
        s[11:13] = np.asarray(inp.agent_vel, dtype=float).reshape(2)
        scans.append(np.asarray(inp.scan, dtype=float).reshape(-1))
        statics.append(np.asarray(inp.static_scan, dtype=float).reshape(-1))
        pxy.append(np.asarray(inp.people_xy, dtype=float).reshape(-1, 2))
        pv.append(np.asarray(inp.people_vel, dtype=float).reshape(-1, 2))
        views.append(
            np.array(
                [(*g.centroid, g.radius_m, g.size, g.nearest_member_m) for g in inp.groups],
                dtype=float,
            ).reshape(-1, 5)
            if grouping or cfg.move_features
            else NO_VIEWS
        )
    return observe_packed(
        states, ragged(scans), ragged(statics), ragged(pxy), ragged(pv), ragged(views), cfg,
        grouping,
    )  # fmt: skip


_Ragged = tuple[NDArray[np.float64], NDArray[np.int64]]
"""Rows of many states stacked, and each state's row offsets (:func:`ragged`)."""


def observe_packed(
    states: NDArray[np.float64],
    scans: _Ragged,
    statics: _Ragged,
    people_xy: _Ragged,
    people_vel: _Ragged,
    views: _Ragged,
    cfg: ObservationConfig,
    grouping: bool,
) -> NDArray[np.float32]:
    """:func:`observation_rows` of inputs already packed as its compiled call reads them:
    ``states`` (n, 13) (columns in :func:`_observe_batch`), and per state its scan, static
    scan, people in view (positions, velocities) and group views (centroid x, y, radius,
    size, nearest member), each stacked over the states (float64, C order) with its offsets.
    The simulator's worlds are packed straight from their state
    (:func:`sango_policy.world.world_observation_rows`), without an :class:`ObservationInput`
    each, and are observed by this same call."""
    width = max(b for _, b in observation_layout(cfg, grouping).values())
    out = np.empty((states.shape[0], width), dtype=np.float32)
    _observe_batch(
        out,
        states,
        *scans,
        *statics,
        *people_xy,
        *people_vel,
        *views,
        KING_DELTAS,
        float(cfg.range_m),
        float(cfg.view_range_m),
        float(cfg.max_speed_mps),
        float(cfg.waypoint_lookahead_m),
        float(cfg.max_group_size),
        cfg.scan_bins,
        cfg.static_sectors,
        cfg.k_people,
        cfg.k_groups,
        grouping,
        cfg.relative_velocity,
        cfg.move_features,
    )
    return out


def build_observation(
    inp: ObservationInput, cfg: ObservationConfig, grouping: bool
) -> dict[str, NDArray[np.float32]]:
    """Dict observation, every entry in [-1, 1] (distances and positions in [0, 1]).

    - agent: position / world size
    - goal: (dx, dy) / world diagonal, distance / world diagonal
    - waypoint: vector (/ lookahead) to the point waypoint_lookahead_m along the static path
    - scan: min-pooled LiDAR ranges / range
    - static: per sector, nearest static obstacle point (distance / range, cos, sin)
    - people: nearest k in view: distance / range, cos, sin of bearing, velocity / max speed
      (relative to the robot's with ``relative_velocity``, else world frame), present flag
      (absent slots are zero)
    - motion (``relative_velocity``): the robot's velocity / max speed
    - groups (SANGO): nearest k groups: centroid distance, cos, sin, radius, size, nearest member
      distance (distances / range; absent slots zero)
    - moves (``move_features``): each king move's predicted personal-zone (and group-zone)
      intrusion

    One row of :func:`build_observations`, so one state and a batch of states are observed by
    the same compiled code.
    """
    return {k: v[0] for k, v in build_observations([inp], cfg, grouping).items()}
