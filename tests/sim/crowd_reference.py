"""The crowd's step as it ran before it was compiled into one call (fac40fb's
Crowd._substep and _respawn, with the same buffers): the reference the tests hold the
compiled step (sango_sim.pedestrians.crowd_step) to, bit for bit, and docs/bench/crowd_step.py
times it against.

Each substep: the arrivals' new destinations and offsets drawn with numpy's own calls, then
the kernels one by one with the ORCA step through ``crowd._orca.velocities`` (which
tests/sim/test_sim_orca.py replaces with one that checks it against pyrvo).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sango_sim import kernels
from sango_sim.pedestrians.crowd import ARRIVE_M, ASTAR, Crowd


def _new_offsets(crowd: Crowd, idx: np.ndarray) -> None:
    jit = crowd.rng.normal(0.0, crowd.cfg.waypoint_noise_m, (len(idx), 2))
    jit[crowd.model[idx] != ASTAR] = 0.0
    crowd.offset[idx] = jit


def _respawn(crowd: Crowd) -> None:
    buf = crowd._arrived
    n_arrived = kernels.arrived_into(
        crowd.pos, crowd.destinations, crowd.dest_k, crowd._moving, ARRIVE_M, buf
    )
    n_dest = len(crowd.destinations)
    if n_arrived == 0 or n_dest < 2:
        return
    done: set[int] = set()
    group_of = crowd.group_of.tolist()
    for i in buf[:n_arrived].tolist():
        if i in done:
            continue
        g = group_of[i]
        k = int(crowd.rng.integers(n_dest - 1))
        dk = k + (k >= int(crowd.dest_k[i]))
        if g >= 0:
            idx = crowd.groups[g]
            crowd.dest_k[idx] = dk
        else:
            crowd.dest_k[i] = dk
        if crowd.model[i] == ASTAR:
            crowd._need_noisy(dk)
        if g >= 0:
            _new_offsets(crowd, idx)
            done.update(idx.tolist())
        else:
            jit = crowd.rng.normal(0.0, crowd.cfg.waypoint_noise_m, (1, 2))
            crowd.offset[i] = jit[0] if crowd.model[i] == ASTAR else 0.0
        crowd.arrivals += 1


def _substep(crowd: Crowd, h: float, robot: Any) -> None:
    if not crowd._moving.size:
        return
    _respawn(crowd)
    plan, cfg = crowd.plan, crowd.cfg
    v_des, new_vel = crowd._scratch
    kernels.desired_velocities(
        crowd.pos, crowd.speed, crowd.model, crowd.standing, crowd.dest_k, crowd.offset,
        crowd._nearest_free, crowd._next_all, crowd._dest_flat, crowd.destinations, plan.free,
        float(plan.cell_m), crowd._walk_leader, crowd._walk_followers, crowd._slot, h, v_des,
    )  # fmt: skip
    new_vel[...] = v_des
    grid = crowd.grid
    rows, cols = grid.cells.shape
    if crowd._wall is None:
        crowd._wall = grid.obstacle_distance(crowd.pos)
    wd, wu = crowd._wall
    if crowd._any_sfm:
        kernels.sfm_velocities(
            crowd.pos, crowd.vel, v_des, crowd.speed, crowd._is_sfm, wd, wu, crowd.radius_m,
            cfg.sfm_tau_s, cfg.sfm_a_people, cfg.sfm_b_people_m, cfg.sfm_a_wall,
            cfg.sfm_b_wall_m, h, new_vel, *(robot[0] if robot else (0.0, 0.0)),
            crowd.robot_radius_m if robot else -1.0,
        )  # fmt: skip
    if crowd._orca is not None:
        crowd._orca.velocities(crowd.pos, crowd.vel, v_des, crowd._orca_idx, robot, new_vel)
    pos, vel = np.empty_like(crowd.pos), np.empty_like(crowd.pos)
    kernels.move_people_into(
        crowd.pos, new_vel, crowd.standing, h, crowd.radius_m, grid.nearest_squares,
        float(grid.resolution_m), rows, cols, wd, wu, pos, vel,
    )  # fmt: skip
    crowd.pos, crowd.vel = pos, vel


def reference_step(
    crowd: Crowd,
    dt_s: float,
    robot_xy: np.ndarray | None = None,
    robot_vel: np.ndarray | None = None,
) -> None:
    """Crowd.step's substeps, one kernel at a time (no step worked out ahead)."""
    if crowd.n == 0:
        return
    robot = None
    if crowd.cfg.react_to_robot and robot_xy is not None:
        v = (0.0, 0.0) if robot_vel is None else (float(robot_vel[0]), float(robot_vel[1]))
        robot = ((float(robot_xy[0]), float(robot_xy[1])), v)
    n_sub = max(1, math.ceil(dt_s / crowd.cfg.substep_s - 1e-9))
    for _ in range(n_sub):
        _substep(crowd, dt_s / n_sub, robot)


def crowd_state(crowd: Crowd) -> tuple[bytes, ...]:
    """Everything a crowd step changes, as bytes."""
    return (
        crowd.pos.tobytes(),
        crowd.vel.tobytes(),
        crowd.dest_k.tobytes(),
        crowd.offset.tobytes(),
        crowd._next_all.tobytes(),
        crowd._noisy_built.tobytes(),
        str(crowd.arrivals).encode(),
        str(crowd.rng.bit_generator.state).encode(),
    )
