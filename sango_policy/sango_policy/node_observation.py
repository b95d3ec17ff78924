"""The policy node's observation input, from decoded topics (plain arrays, no rclpy).

``sango_policy.world.observation_input`` builds an :class:`ObservationInput` from a Simulator
(the env packs the same state for the same compiled builder directly, tested bit for bit
against it: ``world_observation_rows``); the policy node builds the same from ``map``,
``goal_pose``, ``odom``, ``scan``, ``obstacles`` and ``groups`` here, computing what the
topics do not carry exactly as the simulator does: the static-only scan (the same ray
caster on the same grid), the waypoint along the static shortest path (the same
:class:`sango_sim.planning.goal_path.GoalPath`), and the people in view (centre distance
<= ``view_range_m``). A test proves both give identical observations for the same state.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sango_grouping.groups import Group
from sango_sim.config import LidarConfig
from sango_sim.planning.goal_path import GoalPath
from sango_sim.sensors import Lidar
from sango_sim.worlds.grid import GridMap

from .observation import ObservationInput
from .world import group_views


class StaticWorld:
    """What the policy derives once per map and goal: grid, ray caster and goal path.

    ``clearance_m`` is the simulator's ``agent.clearance_m`` (the path keeps it from walls).
    ``reuse`` shares the grid, ray caster and corridor mask of a previous StaticWorld on the
    same cells, beams and clearance, so a new goal only costs the distance field.
    """

    def __init__(
        self,
        cells: NDArray[np.integer],
        resolution_m: float,
        goal_xy: NDArray[np.float64],
        n_beams: int,
        range_m: float,
        clearance_m: float,
        reuse: StaticWorld | None = None,
    ) -> None:
        cells8: NDArray[np.int8] = np.asarray(cells, dtype=np.int8)
        self.grid: GridMap
        self.lidar: Lidar
        self.goal_path: GoalPath
        self.goal_xy = np.asarray(goal_xy, dtype=np.float64).copy()
        self.n_beams, self.range_m = int(n_beams), float(range_m)
        self.clearance_m = float(clearance_m)
        mask = None
        if (
            reuse is not None
            and reuse.grid.resolution_m == resolution_m
            and (reuse.n_beams, reuse.range_m) == (self.n_beams, self.range_m)
            and np.array_equal(reuse.grid.cells, cells8)
        ):
            self.grid, self.lidar = reuse.grid, reuse.lidar
            if reuse.clearance_m == self.clearance_m:
                mask = reuse.goal_path.mask
        else:
            self.grid = GridMap(cells8, resolution_m)
            self.lidar = Lidar(LidarConfig(n_beams=self.n_beams, range_m=self.range_m), self.grid)
        self.goal_path = GoalPath(self.grid, self.goal_xy, self.clearance_m, mask)

    @property
    def world_size_m(self) -> tuple[float, float]:
        return (self.grid.width_m, self.grid.height_m)

    def static_scan(self, agent_xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Ranges against walls and static obstacles only (``Simulator.last_static_scan``)."""
        return self.lidar.grid_ranges(agent_xy)

    def waypoint(self, agent_xy: NDArray[np.float64], lookahead_m: float) -> NDArray[np.float64]:
        """The point ``lookahead_m`` along the static shortest path (``Simulator.waypoint``)."""
        return self.goal_path.waypoint(np.asarray(agent_xy, dtype=np.float64), lookahead_m)


def in_view(
    people_xy: NDArray[np.float64], agent_xy: NDArray[np.float64], view_range_m: float
) -> NDArray[np.int64]:
    """Indices of people whose centre is within ``view_range_m`` (``StepInfo.in_view``)."""
    rel = np.asarray(people_xy, dtype=np.float64).reshape(-1, 2) - agent_xy
    centre = np.hypot(rel[:, 0], rel[:, 1])
    return np.nonzero(centre <= view_range_m)[0]


def node_group_views(
    groups: Sequence[Group],
    member_xy: Sequence[NDArray[np.float64]],
    agent_xy: NDArray[np.float64],
) -> list:
    """``world.group_views`` on the member positions that came with the groups message."""
    visible = [(g, xy) for g, xy in zip(groups, member_xy, strict=True) if g.visible]
    if not visible:
        return []
    # Remembered (invisible) groups may share members with visible ones; only the visible
    # groups' member positions are current, and only visible groups are viewed.
    people = np.full((max(max(g.members) for g, _ in visible) + 1, 2), np.nan)
    for g, xy in visible:
        people[list(g.members)] = xy
    return group_views([g for g, _ in visible], people, np.asarray(agent_xy, dtype=np.float64))


def node_observation_input(
    static: StaticWorld,
    *,
    agent_xy: NDArray[np.float64],
    scan: NDArray[np.float64],
    scan_angle_min: float,
    people_xy: NDArray[np.float64],
    people_vel: NDArray[np.float64],
    groups: Sequence[Group],
    member_xy: Sequence[NDArray[np.float64]],
    view_range_m: float,
    lookahead_m: float,
    step_m: float = 0.0,
    dt_s: float = 0.0,
    agent_vel: NDArray[np.float64] | None = None,
) -> ObservationInput:
    """The ObservationInput of one step, from decoded messages (people in message order);
    ``step_m`` and ``dt_s`` are the simulator's move length and step period (the ``moves``
    entry needs them); ``agent_vel`` is odometry's twist (the robot's last move / dt)."""
    agent = np.asarray(agent_xy, dtype=np.float64)
    pxy = np.asarray(people_xy, dtype=np.float64).reshape(-1, 2)
    pv = np.asarray(people_vel, dtype=np.float64).reshape(-1, 2)
    view = in_view(pxy, agent, view_range_m)
    return ObservationInput(
        agent_xy=agent,
        goal_xy=np.asarray(static.goal_xy, dtype=np.float64),
        waypoint_xy=static.waypoint(agent, lookahead_m),
        world_size_m=static.world_size_m,
        scan=np.asarray(scan, dtype=np.float64),
        static_scan=static.static_scan(agent),
        scan_angle_min=float(scan_angle_min),
        people_xy=pxy[view],
        people_vel=pv[view],
        groups=node_group_views(groups, member_xy, agent),
        step_m=float(step_m),
        dt_s=float(dt_s),
        agent_vel=np.zeros(2) if agent_vel is None else np.asarray(agent_vel, dtype=np.float64),
    )
