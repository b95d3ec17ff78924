"""ORCA (RVO2's reciprocal avoidance) among people, on the compiled RVO2 step of ``rvo2``."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..config import PeopleConfig
from . import rvo2


class OrcaCrowd:
    """All people live in one RVO2 simulation; only ORCA people take its velocities.

    The others are set each substep with their own position and velocity, so ORCA people
    avoid them too; they consider no neighbours themselves, so no solver time goes to
    velocities nobody reads. Walls are enforced by the crowd's wall constraint afterwards.
    The simulation is RVO2 2.0.3's own, compiled (:mod:`.rvo2`): the same velocities as the
    pyrvo bindings bit for bit (tests/sim/test_sim_orca.py), without one Python call per agent
    and quantity.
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
        # RVO2's set-up as pyrvo was given it: defaults (the maximum speed the largest one),
        # one agent per person, each person's own maximum speed, bystanders without
        # neighbours, then the robot at the origin with its own radius.
        self.state = rvo2.Rvo2State(
            dt_s,
            cfg.orca_neighbor_dist_m,
            cfg.orca_max_neighbors,
            cfg.orca_time_horizon_s,
            float(radius_m) + 0.02,
            float(np.max(max_speed, initial=1.0)),
        )
        st = self.state
        for p in pos.tolist():
            st.add_agent(p)
        self.robot_id = None if robot_radius_m is None else st.add_agent((0.0, 0.0))
        st.freeze()
        n = len(pos)
        st.max_speed[:n] = np.asarray(max_speed, float)
        passive = np.ones(n, dtype=bool)
        passive[orca_idx] = False
        st.max_neighbors[:n][passive] = 0
        if robot_radius_m is not None:
            st.max_neighbors[n] = 0
            st.radius[n] = float(robot_radius_m) + 0.02
        self._no_robot = np.zeros(4)

    def robot_args(
        self, robot: tuple[tuple[float, float], tuple[float, float]] | None
    ) -> tuple[NDArray[np.float64], int]:
        """The compiled step's robot arguments: (x, y, vx, vy) and the mode (0: no robot in
        the simulation; 1: it keeps what the simulation holds; 2: set to ``robot``)."""
        if self.robot_id is None:
            return self._no_robot, 0
        if robot is None:
            return self._no_robot, 1
        return np.array([robot[0][0], robot[0][1], robot[1][0], robot[1][1]], float), 2

    def velocities(
        self,
        pos: NDArray[np.float64],
        vel: NDArray[np.float64],
        v_pref: NDArray[np.float64],
        orca_idx: NDArray[np.int64],
        robot: tuple[tuple[float, float], tuple[float, float]] | None = None,
        out: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """New velocities of the people in ``orca_idx`` after one ORCA step; ``robot``:
        (position, velocity) of the robot when it is in the simulation (None: it keeps what
        the simulation holds). With ``out`` (one row per person), they are written into its
        rows ``orca_idx``, which is returned."""
        rob, mode = self.robot_args(robot)
        st = self.state
        # The compiled step indexes without bounds checks: wrong shapes must not reach it
        # (it checks orca_idx itself, without a Python-level pass over it each substep).
        n = len(st.pos) - (self.robot_id is not None)
        if pos.shape != (n, 2) or vel.shape != (n, 2) or v_pref.shape != (n, 2):
            raise ValueError(f"ORCA: positions, velocities and preferred ones of {n} people")
        if out is not None and out.shape != (n, 2):
            raise ValueError(f"ORCA: out must have one row per person ({n})")
        into = np.empty((n, 2)) if out is None else out
        rvo2.people_step(
            pos, vel, v_pref, orca_idx, rob, mode, st.pos, st.vel, st.pref, st.max_speed,
            st.radius, st.neighbor_dist, st.horizon, st.max_neighbors, st.order, st.tree,
            st.box, st.new_vel, st.dt, into,
        )  # fmt: skip
        return into if out is not None else into[orca_idx]
