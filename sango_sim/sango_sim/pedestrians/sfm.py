"""Social Force Model accelerations (Helbing & Molnar), vectorised over people."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ..config import PeopleConfig

#: Above this many people, neighbour pairs come from a k-d tree instead of a dense matrix.
DENSE_MAX = 256


def neighbour_pairs(pos: NDArray[np.float64], cutoff: float) -> tuple[NDArray[np.int64], ...]:
    """Index pairs (i, j), i != j, both directions, of people closer than ``cutoff``."""
    n = len(pos)
    if n < 2:
        e = np.zeros(0, dtype=np.int64)
        return e, e
    if n <= DENSE_MAX:
        d = pos[:, None, :] - pos[None, :, :]
        d2 = np.einsum("ijk,ijk->ij", d, d)
        np.fill_diagonal(d2, np.inf)
        i, j = np.nonzero(d2 < cutoff * cutoff)
        return i, j
    pairs = cKDTree(pos).query_pairs(cutoff, output_type="ndarray")
    return np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])


def sfm_acceleration(
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    v_des: NDArray[np.float64],
    wall_dist: NDArray[np.float64],
    wall_unit: NDArray[np.float64],
    radius_m: float,
    cfg: PeopleConfig,
) -> NDArray[np.float64]:
    """Goal attraction + person repulsion + wall repulsion (cohesion is added by the crowd)."""
    acc = (v_des - vel) / cfg.sfm_tau_s  # relaxation; the crowd integrates it implicitly
    cutoff = 2 * radius_m + 4 * cfg.sfm_b_people_m + 0.5
    i, j = neighbour_pairs(pos, cutoff)
    if len(i):
        diff = pos[i] - pos[j]
        d = np.maximum(np.hypot(diff[:, 0], diff[:, 1]), 1e-6)
        mag = cfg.sfm_a_people * np.exp((2 * radius_m - d) / cfg.sfm_b_people_m)
        f = (mag / d)[:, None] * diff
        n = len(pos)
        acc[:, 0] += np.bincount(i, weights=f[:, 0], minlength=n)
        acc[:, 1] += np.bincount(i, weights=f[:, 1], minlength=n)
    fin = np.isfinite(wall_dist)
    if fin.any():
        mag_w = np.where(
            fin,
            cfg.sfm_a_wall * np.exp((radius_m - np.where(fin, wall_dist, 0)) / cfg.sfm_b_wall_m),
            0.0,
        )
        acc += mag_w[:, None] * wall_unit
    return acc
