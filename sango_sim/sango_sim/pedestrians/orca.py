"""ORCA through RVO2 (the pyrvo bindings): reciprocal avoidance among people."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable
from itertools import islice
from typing import Any

import numpy as np
import pyrvo
from numpy.typing import NDArray

from .. import kernels
from ..config import PeopleConfig

_REACH_MARGIN_M = 1e-3
"""Added to the ORCA neighbour distance when deciding who may be someone's neighbour: far
more than float32 rounding of positions, so nobody RVO2 counts as a neighbour is left out."""


def _call_each(f: Callable[..., object], *args: Iterable[Any]) -> None:
    """``f(*row)`` for each row of the argument iterables, looped in C (map, consumed by a
    deque that keeps nothing): one Python-level call for a whole run of pyrvo calls."""
    deque(map(f, *args), maxlen=0)


class OrcaCrowd:
    """All people live in one RVO2 simulator; only ORCA people take its velocities.

    The others are pushed in each substep with their own position and velocity, so ORCA people
    avoid them too; they consider no neighbours themselves, so RVO2 spends no solver time on
    velocities nobody reads. Walls are enforced by the crowd's wall constraint afterwards.

    pyrvo takes one Python call per agent and quantity, and those calls cost more than RVO2's
    step itself, so a float32 mirror of what RVO2 holds (``_held``, NaN where not known)
    lets a substep skip every call that would not change a value RVO2 reads: a position RVO2
    already holds (standing people, a robot that did not move), a velocity no ORCA person
    can read (nobody within the neighbour distance) or already held, and the whole exchange
    for an ORCA person with nobody within reach, whose new velocity RVO2 would return as its
    preferred one (see kernels.orca_plan). Every value RVO2 reads is the one it would read
    with every call made, so its results are the same bit for bit.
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
        self.ids = list(map(self.sim.add_agent, map(tuple, pos.tolist())))
        _call_each(self.sim.set_agent_max_speed, self.ids, np.asarray(max_speed, float).tolist())
        passive = np.ones(len(pos), dtype=bool)
        passive[orca_idx] = False
        passive_ids = np.nonzero(passive)[0].tolist()
        _call_each(self.sim.set_agent_max_neighbors, passive_ids, [0] * len(passive_ids))
        self.robot_id: int | None = None
        if robot_radius_m is not None:
            self.robot_id = self.sim.add_agent((0.0, 0.0))
            self.sim.set_agent_max_neighbors(self.robot_id, 0)
            self.sim.set_agent_radius(self.robot_id, float(robot_radius_m) + 0.02)
        # The mirror (see kernels.orca_plan): per agent (people, then the robot) position,
        # velocity, preferred velocity as RVO2 holds them, and the maximum speed. Agents start
        # where they were added, at rest, with no preferred velocity.
        m = len(pos) + (self.robot_id is not None)
        k = len(orca_idx)
        self._held = np.zeros((m, 7), dtype=np.float32)
        self._held[: len(pos), :2] = pos
        self._held[: len(pos), 6] = max_speed
        self._reach2 = float((cfg.orca_neighbor_dist_m + _REACH_MARGIN_M) ** 2)
        self._ids = np.zeros(2 * m + 2 * k, dtype=np.int64)
        self._vals = np.zeros((2, 2 * m + k))
        self._flags = np.zeros(m + k, dtype=np.int8)
        self._last = np.zeros((len(pos), 2))  # the last output, whose read rows RVO2 holds
        self._n_last = 0
        self._no_robot = np.zeros(4)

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
        (position, velocity) of the robot when it is in the simulation. With ``out`` (one
        row per person), they are written into its rows ``orca_idx``, which is returned."""
        sim = self.sim
        if self.robot_id is None:
            mode, rob = 0, self._no_robot
        elif robot is None:
            mode, rob = 1, self._no_robot  # the robot keeps what RVO2 holds
        else:
            mode, rob = 2, np.array([robot[0][0], robot[0][1], robot[1][0], robot[1][1]], float)
        into = np.empty((len(pos), 2)) if out is None else out
        a, b, c, n_read = kernels.orca_plan(
            pos,
            vel,
            v_pref,
            orca_idx,
            rob,
            mode,
            self._held,
            self._reach2,
            self._last,
            self._n_last,
            self._ids,
            self._vals,
            self._flags,
            into,
        )
        ids = self._ids.tolist()  # the three runs to set, and at the tail the people to read
        xy = zip(self._vals[0, :c].tolist(), self._vals[1, :c].tolist())
        _call_each(sim.set_agent_position, ids[:a], islice(xy, a))
        _call_each(sim.set_agent_velocity, ids[a:b], islice(xy, b - a))
        _call_each(sim.set_agent_pref_velocity, ids[b:c], xy)
        sim.do_step()
        tail = len(ids) - len(orca_idx)
        get = sim.get_agent_velocity
        for i in ids[tail : tail + n_read]:
            into[i] = get(i).to_tuple()
        # Into the mirror at the next call (a copy: the caller may change its array).
        self._last, self._n_last = into.copy(), n_read
        return into if out is not None else into[orca_idx]
