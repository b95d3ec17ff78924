"""The crowd's step in one compiled call: every substep's arrival check, preferred
velocities, social forces, ORCA and the move with the wall constraint.

:meth:`Crowd.step <sango_sim.pedestrians.crowd.Crowd.step>` used to run each substep as five
kernel calls with Python between them. Now one call runs the substeps and stops only where
someone arrives at a destination: the new destinations and waypoint offsets are drawn in
Python (handing numpy's generator to a numba function costs about 50 times what an array
does, about what fusing the calls saves; docs/bench/crowd_step.py), then the call goes on. The
same people, bit for bit (tests/sim/test_sim_fastpath.py compares the trajectories with the
step kernel by kernel, tests/sim/crowd_reference.py).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from numba import njit

from .. import kernels
from . import rvo2


@njit(cache=True, nogil=True)
def crowd_step(
    first: int,
    n_sub: int,
    h: float,
    arrived_first: bool,
    pos: np.ndarray,
    vel: np.ndarray,
    speed: np.ndarray,
    model: np.ndarray,
    standing: np.ndarray,
    dest_k: np.ndarray,
    offset: np.ndarray,
    moving: np.ndarray,
    arrive_m: float,
    arrived: np.ndarray,
    nearest_free: np.ndarray,
    next_all: np.ndarray,
    dest_flat: np.ndarray,
    destinations: np.ndarray,
    plan_free: np.ndarray,
    cell_m: float,
    walk_leader: np.ndarray,
    walk_followers: np.ndarray,
    slot: np.ndarray,
    v_des: np.ndarray,
    new_vel: np.ndarray,
    wall_dist: np.ndarray,
    wall_unit: np.ndarray,
    nearest: np.ndarray,
    res: float,
    rows: int,
    cols: int,
    radius: float,
    any_sfm: bool,
    is_sfm: np.ndarray,
    sfm: np.ndarray,
    robot_x: float,
    robot_y: float,
    sfm_robot_radius: float,
    orca_idx: np.ndarray,
    robot: np.ndarray,
    robot_mode: int,
    st_pos: np.ndarray,
    st_vel: np.ndarray,
    st_pref: np.ndarray,
    st_max_speed: np.ndarray,
    st_radius: np.ndarray,
    st_neighbor_dist: np.ndarray,
    st_horizon: np.ndarray,
    st_max_neighbors: np.ndarray,
    st_order: np.ndarray,
    st_tree: np.ndarray,
    st_box: np.ndarray,
    st_new_vel: np.ndarray,
    st_dt: np.float32,
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Substeps ``first`` to ``n_sub - 1`` of ``h`` s from (``pos``, ``vel``), until one
    where someone arrives at a destination (with two or more destinations to choose from):
    returns the new positions and velocities (new arrays; the old ones are left as they are),
    the substep it stopped at (``n_sub`` when it did them all) and how many arrived there
    (their rows, in ``moving``'s order, in ``arrived``). Stopped before any substep ran, it
    returns ``pos`` and ``vel`` themselves. The caller draws their new
    destinations and calls again from that substep with ``arrived_first``, which skips the
    first substep's arrivals. Each substep: preferred velocities, new velocities (the
    preferred ones; social forces for the ``is_sfm`` people when ``any_sfm``, ``sfm``
    holding tau, A and B for people and walls; ORCA for ``orca_idx``, when any), then the
    move, which also brings ``wall_dist`` and ``wall_unit`` to the new positions."""
    for sub in range(first, n_sub):
        if not (arrived_first and sub == first) and destinations.shape[0] >= 2:
            n_arrived = kernels.arrived_into(pos, destinations, dest_k, moving, arrive_m, arrived)
            if n_arrived:
                return pos, vel, sub, n_arrived
        kernels.desired_velocities(
            pos, speed, model, standing, dest_k, offset, nearest_free, next_all, dest_flat,
            destinations, plan_free, cell_m, walk_leader, walk_followers, slot, h, v_des,
        )  # fmt: skip
        new_vel[...] = v_des
        if any_sfm:
            kernels.sfm_velocities(
                pos, vel, v_des, speed, is_sfm, wall_dist, wall_unit, radius, sfm[0], sfm[1],
                sfm[2], sfm[3], sfm[4], h, new_vel, robot_x, robot_y, sfm_robot_radius,
            )  # fmt: skip
        if orca_idx.shape[0]:
            rvo2.people_step(
                pos, vel, v_des, orca_idx, robot, robot_mode, st_pos, st_vel, st_pref,
                st_max_speed, st_radius, st_neighbor_dist, st_horizon, st_max_neighbors,
                st_order, st_tree, st_box, st_new_vel, st_dt, new_vel,
            )  # fmt: skip
        new_pos = np.empty_like(pos)
        out_vel = np.empty_like(pos)
        kernels.move_people_into(
            pos, new_vel, standing, h, radius, nearest, res, rows, cols, wall_dist, wall_unit,
            new_pos, out_vel,
        )  # fmt: skip
        pos, vel = new_pos, out_vel
    return pos, vel, n_sub, 0


def _stamp_with_callees(dispatcher: Any, *modules: ModuleType) -> None:
    """Make ``dispatcher``'s disk cache stale when any of ``modules`` changes, not only its
    own file: numba judges a cached function by its own source file's stamp, but a cached
    caller holds its callees' machine code, so an edit to kernels.py or rvo2.py alone would
    otherwise leave Crowd.step running the old kernels. The stamp saved with the cache and
    compared on loading becomes (its own, each module's sha256): the contents, as numba's
    own stamp is, so touching a file recompiles nothing. numba's cache object
    is not public API (numba is pinned, constraints.txt); if its layout is not the one this
    expects, caching is turned off for the dispatcher instead (compiled once per process)."""
    cache: Any = getattr(dispatcher, "_cache", None)
    cache_file: Any = getattr(cache, "_cache_file", None)
    stamp = getattr(cache_file, "_source_stamp", None)
    if stamp is None:
        if hasattr(cache, "disable"):
            cache.disable()
        return
    deps = tuple(hashlib.sha256(Path(m.__file__ or "").read_bytes()).digest() for m in modules)
    cache_file._source_stamp = (stamp, deps)


_stamp_with_callees(crowd_step, kernels, rvo2)
