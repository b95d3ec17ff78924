"""The simulator core: one world, one robot doing king's moves, a crowd, a pseudo-LiDAR.

Pure numpy; the Gymnasium env, the ROS sim node and the CLI all drive this class.
"""

from __future__ import annotations

import io
import pickle
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from . import kernels
from .actions import STAY, move_delta
from .config import SimConfig
from .errors import PlacementError
from .pedestrians import Crowd
from .planning.goal_path import GoalPath, nearest_mask_cells, path_mask
from .planning.plan_grid import PlanGrid
from .sensors import Lidar
from .worlds import BOUNDARY, FREE, GridMap, blueprint_to_cells, build_cog_cells, load_blueprint
from .worlds.blueprint import resolve_blueprint


@dataclass
class StepInfo:
    """What happened in one step: everything the reward and the metrics need."""

    t: int
    action: int
    collision: str  # "none" | "dynamic" | "static" | "boundary" (dynamic wins over the others)
    blocked: str  # "none" | "static" | "boundary": the move was refused
    collided_people: NDArray[np.int64]
    people_gap_m: NDArray[np.float64]  # surface-to-surface distance to every person
    in_view: NDArray[np.int64]  # people within lidar.view_range_m
    dist_to_goal_m: float
    prev_dist_to_goal_m: float
    geo_dist_to_goal_m: float  # along the static shortest path (what progress is measured by)
    prev_geo_dist_to_goal_m: float
    boundary_dist_m: float
    reached_goal: bool
    timeout: bool


_GoalKey = tuple[float, float, float, float, GoalPath]
"""(x, y, goal x, goal y, goal path): what the distances to the goal are a function of."""


@dataclass(frozen=True)
class _StaticWorld:
    """What depends only on the static cells: built once for a blueprint world."""

    grid: GridMap
    lidar: Lidar
    path_mask: NDArray[np.bool_]  # cells the robot's start, goal and shortest path may use
    mask_nearest: NDArray[np.int64]  # nearest path_mask cell of every cell
    labels: NDArray[np.int32]  # connected regions of path_mask
    plan: PlanGrid  # the people's planning grid
    centers: NDArray[np.float64]  # centre of every path_mask cell (row-major order)
    regions: NDArray[np.int32]  # the region label of each of those cells
    members: dict[int, tuple[NDArray[np.int64], NDArray[np.float64]]]
    """Per region label: its cells (indices into centers, ascending) and their centres."""


def _region_members(
    centers: NDArray[np.float64], regions: NDArray[np.int32]
) -> dict[int, tuple[NDArray[np.int64], NDArray[np.float64]]]:
    """Per region label, the indices of its cells (ascending) and their centres, so drawing a
    goal in the start's region does not scan every cell of the corridor."""
    order = np.argsort(regions, kind="stable")
    split = np.flatnonzero(np.diff(regions[order])) + 1
    return {
        int(regions[idx[0]]): (idx, np.ascontiguousarray(centers[idx]))
        for idx in np.split(order, split)
        if len(idx)
    }


class Simulator:
    """A SANGO world. ``reset(seed)`` then ``step(action)`` until ``reached_goal`` or timeout."""

    def __init__(
        self, config: SimConfig, seed: int | None = None, static_of: Simulator | None = None
    ) -> None:
        """``static_of``: a simulator of the same config whose static world (a blueprint's
        grid, sensor tables, planning grid and their caches) this one shares instead of
        building its own; every cache in it holds pure functions of the static cells."""
        self.config = config
        self._seed = seed
        self.rng = np.random.default_rng(seed)
        self._static_cells: NDArray[np.int8] | None = None
        self._world: _StaticWorld | None = None
        if static_of is not None:
            if static_of.config != config:
                raise ValueError("static_of: a simulator of a different config")
            self._static_cells, self._world = static_of._static_cells, static_of._world
        elif config.world.kind == "mosang":
            path = resolve_blueprint(config.world.blueprint)
            grey = load_blueprint(path)
            self._static_cells = blueprint_to_cells(grey, config.world, source=str(path))
        self.grid: GridMap
        self.crowd: Crowd
        self.lidar: Lidar
        self.goal_path: GoalPath
        self.t = 0
        self.episode = -1
        self._distances: tuple[_GoalKey, tuple[float, float]] | None = None
        self._waypoint: tuple[tuple[float, float, float, GoalPath], NDArray[np.float64]] | None
        self._waypoint = None
        self.reset(seed)

    # ----------------------------------------------------------------- episode
    def reset(self, seed: int | None = None) -> StepInfo:
        """New episode; same seed, same world, people and trajectories."""
        cfg = self.config
        if hasattr(self, "crowd"):  # a step worked out ahead (step_ahead) is not taken
            self.crowd.discard_ahead()
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.episode += 1
        if self._static_cells is None or self._world is None:
            # A MOSANG blueprint is the same every episode: its grid, sensor tables, start/goal
            # corridor and people's planning grid are built once; a COG hall is new each time.
            cells = self._static_cells
            if cells is None:
                cells = build_cog_cells(cfg.world, self.rng)
            grid = GridMap(cells, cfg.world.resolution_m)
            mask = path_mask(grid, cfg.agent.clearance_m)
            labels, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
            rows, cols = np.nonzero(mask)
            centers = grid.center_of(rows, cols)
            regions = labels[rows, cols]
            self._world = _StaticWorld(
                grid,
                Lidar(cfg.lidar, grid),
                mask,
                nearest_mask_cells(mask),
                labels,
                Crowd.plan_grid(grid, cfg.people),
                centers,
                regions,
                _region_members(centers, regions),
            )
        w = self._world
        self.grid = w.grid
        self.lidar = w.lidar
        self.agent_xy, self.goal_xy = self._sample_start_goal(w)
        self.crowd = Crowd(
            cfg.people,
            self.grid,
            self.rng,
            keep_clear=[self.agent_xy, self.goal_xy],
            keep_clear_m=max(1.0, cfg.agent.radius_m + cfg.people.radius_m + 0.5),
            plan=w.plan,
            robot_radius_m=cfg.agent.radius_m,
        )
        self.t = 0
        self.trail = [self.agent_xy.copy()]
        d, self.shortest_path_m = self._goal_distances(
            float(self.agent_xy[0]), float(self.agent_xy[1])
        )
        info = self._info(STAY, "none", d, self.shortest_path_m)
        self.last_info = info
        self.last_scan, self.last_static_scan = self.lidar.scan_both(
            self.agent_xy, self.crowd.pos, self.crowd.radius_m
        )
        return info

    def _sample_start_goal(
        self, w: _StaticWorld
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        cfg = self.config.agent
        g = w.grid
        mask = w.path_mask
        centers, lab = w.centers, w.regions
        if len(centers) < 2:
            raise PlacementError(
                f"agent.clearance_m: no free cell keeps {cfg.clearance_m:g} m from obstacles"
            )
        cand = np.arange(len(centers))
        for _ in range(200):
            a = int(self.rng.choice(cand))
            same, pts = w.members[int(lab[a])]  # the cells of a's region, as lab == lab[a]
            ca = centers[a]
            far = same[np.hypot(pts[:, 0] - ca[0], pts[:, 1] - ca[1]) >= cfg.min_start_goal_m]
            if len(far) == 0:
                continue
            b = int(self.rng.choice(far))
            start, goal = centers[a].copy(), centers[b].copy()
            self.goal_path = GoalPath(g, goal, cfg.clearance_m, mask, w.mask_nearest)
            if np.isfinite(self.goal_path.geodesic_m(start)):
                return start, goal
        raise PlacementError(
            f"agent.min_start_goal_m: no reachable start/goal pair {cfg.min_start_goal_m:g} m "
            "apart in this world"
        )

    # ----------------------------------------------------------------- transfer
    @property
    def static_world(self) -> bool:
        """Whether the static world (grid, sensor tables, planning grid) stays from episode
        to episode: a blueprint's does; a COG hall is drawn anew at every reset."""
        return self._static_cells is not None

    def _static_parts(self) -> dict[str, Any]:
        """The objects of the static world (and the config) an episode refers to, by name:
        what :meth:`dumps_episode` leaves out and :meth:`loads_episode` links back."""
        w = self._world
        assert w is not None and self._static_cells is not None
        return {
            "config": self.config,
            "people": self.config.people,
            "cells": self._static_cells,
            "world": w,
            "grid": w.grid,
            "lidar": w.lidar,
            "path_mask": w.path_mask,
            "mask_nearest": w.mask_nearest,
            "plan": w.plan,
            "plan_nearest_free": w.plan.nearest_free_flat,
        }

    def dumps_episode(self, tag: int | None = None) -> bytes | None:
        """This simulator's state (the episode a reset started and every step since) as bytes,
        without its static world, which :meth:`loads_episode` takes from another simulator of
        the same config: another process (training's helper) can then start an episode for
        this one. None for a world that is not static (:attr:`static_world`).

        ``tag`` (e.g. the episode's seed) goes with them, and :meth:`loads_episode` checks
        it. The bytes are a pickle, exchanged only between this project's own processes
        (forked from one another); they are never read from a file."""
        if not self.static_world:
            return None
        table = {id(v): k for k, v in self._static_parts().items()}
        buf = io.BytesIO()
        pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
        pickler.persistent_id = lambda obj: table.get(id(obj))  # type: ignore[method-assign]
        pickler.dump((repr(self.config), tag, self))  # the config's repr, to check it by
        return buf.getvalue()

    @classmethod
    def loads_episode(
        cls, data: bytes | memoryview, static_of: Simulator, tag: int | None = None
    ) -> Simulator:
        """The simulator :meth:`dumps_episode` wrote, on ``static_of``'s static world (a
        simulator of the same config): it goes on exactly as the one that wrote it would,
        and shares ``static_of``'s grid, sensor tables and planning grid, as a simulator
        built with ``static_of`` does. ValueError when the bytes are not of ``static_of``'s
        config, or were written with another ``tag``."""
        parts = static_of._static_parts()
        unpickler = pickle.Unpickler(io.BytesIO(data))
        unpickler.persistent_load = parts.__getitem__  # type: ignore[method-assign]
        try:
            config, written_tag, sim = unpickler.load()
        except KeyError:  # a static part this world does not have
            config, written_tag, sim = None, None, None
        if config != repr(static_of.config) or not isinstance(sim, Simulator):
            raise ValueError("loads_episode: not an episode of this simulator's config")
        if written_tag != tag:
            raise ValueError(f"loads_episode: the episode of tag {written_tag}, not {tag}")
        return sim

    # ----------------------------------------------------------------- stepping
    def step(self, action: int) -> StepInfo:
        """Apply one king move, advance people by dt, sense, and report."""
        cfg = self.config
        delta = move_delta(action)
        ax, ay = float(self.agent_xy[0]), float(self.agent_xy[1])
        prev_d, prev_geo = self._goal_distances(ax, ay)
        blocked = "none"
        if action != STAY:
            # The points k cells along the move, in scalar arithmetic: the same roundings as
            # agent_xy + delta * (k * res) element by element.
            dx, dy = int(delta[0]), int(delta[1])
            n = cfg.agent.step_cells
            kind = self.grid.first_blocked(ax, ay, dx, dy, n)
            if kind != FREE:
                blocked = "boundary" if kind == BOUNDARY else "static"
            else:
                hop = n * self.grid.resolution_m
                self.agent_xy = np.array([ax + dx * hop, ay + dy * hop])
        robot_vel = None
        if self.crowd.cfg.react_to_robot:
            robot_vel = (self.agent_xy - np.array([ax, ay])) / cfg.dt_s
        self.crowd.step(cfg.dt_s, self.agent_xy, robot_vel)
        self.t += 1
        self.trail.append(self.agent_xy.copy())
        info = self._info(int(action), blocked, prev_d, prev_geo)
        self.last_info = info
        self.last_scan, self.last_static_scan = self.lidar.scan_both(
            self.agent_xy, self.crowd.pos, self.crowd.radius_m
        )
        return info

    def step_ahead(self) -> bool:
        """Move the people of the next :meth:`step` now when they ignore the robot
        (:meth:`Crowd.step_ahead`); the state shown stays this step's and the next step is
        the same. False when there is nothing to do ahead."""
        return self.crowd.step_ahead(self.config.dt_s)

    @property
    def agent_vel(self) -> NDArray[np.float64]:
        """The robot's velocity (m/s): its last move / dt (zero right after a reset)."""
        if len(self.trail) < 2:
            return np.zeros(2)
        return (self.trail[-1] - self.trail[-2]) / self.config.dt_s

    def _goal_distances(self, x: float, y: float) -> tuple[float, float]:
        """(straight-line, geodesic) distance from (x, y) to the goal.

        Each step needs them at the robot's old position (progress) and at its new one, which
        is the next step's old one: the last answer is kept with the point and the goal it
        was for, so a step computes them once unless someone moved the robot or the goal."""
        gx, gy = float(self.goal_xy[0]), float(self.goal_xy[1])
        key = (x, y, gx, gy, self.goal_path)
        if self._distances is not None and self._distances[0] == key:
            return self._distances[1]
        d = float(np.hypot(gx - x, gy - y))
        out = (d, self.goal_path.geodesic_at(x, y))
        self._distances = (key, out)
        return out

    def _info(self, action: int, blocked: str, prev_d: float, prev_geo: float) -> StepInfo:
        cfg = self.config
        ax, ay = float(self.agent_xy[0]), float(self.agent_xy[1])
        gap, hit, in_view = kernels.people_gaps(
            self.crowd.pos,
            ax,
            ay,
            cfg.agent.radius_m + self.crowd.radius_m,
            cfg.lidar.view_range_m,
        )
        collision = "dynamic" if len(hit) else blocked
        d, geo = self._goal_distances(ax, ay)
        reached = d <= cfg.agent.goal_tolerance_m
        return StepInfo(
            t=self.t,
            action=action,
            collision=collision,
            blocked=blocked,
            collided_people=hit,
            people_gap_m=gap,
            in_view=in_view,
            dist_to_goal_m=d,
            prev_dist_to_goal_m=prev_d,
            geo_dist_to_goal_m=geo,
            prev_geo_dist_to_goal_m=prev_geo,
            boundary_dist_m=self.grid.boundary_distance_at(ax, ay),
            reached_goal=bool(reached),
            timeout=bool(self.t >= cfg.tau and not reached),
        )

    # ----------------------------------------------------------------- queries
    def geodesic_to_goal(self, xy: NDArray[np.float64]) -> float:
        """Static shortest-path distance (m) from a point to the goal (see GoalPath)."""
        return self.goal_path.geodesic_m(xy)

    def waypoint(self, lookahead_m: float = 1.0) -> NDArray[np.float64]:
        """The point ``lookahead_m`` along the static shortest path to the goal (a new array).

        The observation and a demonstrator both ask for it at the same point in a step, so
        the last answer is kept with the point, the look-ahead and the goal it was for."""
        x, y = float(self.agent_xy[0]), float(self.agent_xy[1])
        key = (x, y, float(lookahead_m), self.goal_path)
        if self._waypoint is None or self._waypoint[0] != key:
            self._waypoint = (key, self.goal_path.waypoint(self.agent_xy, lookahead_m))
        return self._waypoint[1].copy()
