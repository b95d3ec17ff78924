"""ORCA through RVO2 (the pyrvo bindings): reciprocal avoidance among people."""

from __future__ import annotations

import numpy as np
import pyrvo
from numpy.typing import NDArray

from ..config import PeopleConfig


class OrcaCrowd:
    """All people live in one RVO2 simulator; only ORCA people take its velocities.

    The others are pushed in each substep with their own position and velocity, so ORCA people
    avoid them too; they consider no neighbours themselves, so RVO2 spends no solver time on
    velocities nobody reads. Walls are enforced by the crowd's wall constraint afterwards.
    """

    def __init__(
        self,
        pos: NDArray[np.float64],
        max_speed: NDArray[np.float64],
        orca_idx: NDArray[np.int64],
        radius_m: float,
        cfg: PeopleConfig,
        dt_s: float,
        robot_radius_m: float | None = None,
    ) -> None:
        """``robot_radius_m``: also put the robot in, as an agent ORCA people avoid."""
        self.sim = pyrvo.RVOSimulator()
        self.sim.set_time_step(float(dt_s))
        self.sim.set_agent_defaults(
            cfg.orca_neighbor_dist_m,
            cfg.orca_max_neighbors,
            cfg.orca_time_horizon_s,
            1.0,
            float(radius_m) + 0.02,
            float(np.max(max_speed, initial=1.0)),
            (0.0, 0.0),
        )
        self.ids = [self.sim.add_agent((float(x), float(y))) for x, y in pos]
        for i, s in zip(self.ids, max_speed):
            self.sim.set_agent_max_speed(i, float(s))
        passive = np.ones(len(pos), dtype=bool)
        passive[orca_idx] = False
        for i in np.nonzero(passive)[0].tolist():
            self.sim.set_agent_max_neighbors(i, 0)
        self.robot_id: int | None = None
        if robot_radius_m is not None:
            self.robot_id = self.sim.add_agent((0.0, 0.0))
            self.sim.set_agent_max_neighbors(self.robot_id, 0)
            self.sim.set_agent_radius(self.robot_id, float(robot_radius_m) + 0.02)

    def velocities(
        self,
        pos: NDArray[np.float64],
        vel: NDArray[np.float64],
        v_pref: NDArray[np.float64],
        orca_idx: NDArray[np.int64],
        robot: tuple[tuple[float, float], tuple[float, float]] | None = None,
    ) -> NDArray[np.float64]:
        """New velocities of the people in ``orca_idx`` after one ORCA step; ``robot``:
        (position, velocity) of the robot when it is in the simulation."""
        sim = self.sim
        set_pos, set_vel = sim.set_agent_position, sim.set_agent_velocity
        for i, p, v in zip(range(len(pos)), pos.tolist(), vel.tolist()):
            set_pos(i, p)
            set_vel(i, v)
        if self.robot_id is not None and robot is not None:
            set_pos(self.robot_id, robot[0])
            set_vel(self.robot_id, robot[1])
        set_pref = sim.set_agent_pref_velocity
        for i, v in zip(orca_idx.tolist(), v_pref[orca_idx].tolist()):
            set_pref(i, v)
        sim.do_step()
        out = np.empty((len(orca_idx), 2))
        for k, i in enumerate(orca_idx.tolist()):
            v = sim.get_agent_velocity(i)
            out[k, 0] = v.x
            out[k, 1] = v.y
        return out
