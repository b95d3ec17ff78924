"""Pseudo-LiDAR: rays against the occupancy grid and against people as circles (numpy)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..config import LidarConfig
from ..worlds.grid import GridMap


class Lidar:
    """``n_beams`` rays over 2*pi starting at angle 0 (the +x axis), counter-clockwise.

    Grid hits are found by sampling each ray every half cell: a range is exact to within half
    a cell. Circle hits are analytic. Ranges beyond ``range_m`` read ``range_m``.
    """

    def __init__(self, cfg: LidarConfig, grid: GridMap) -> None:
        self.cfg = cfg
        self.grid = grid
        self.angles: NDArray[np.float64] = np.arange(cfg.n_beams, dtype=np.float64) * (
            2 * np.pi / cfg.n_beams
        )
        self.dirs = np.stack([np.cos(self.angles), np.sin(self.angles)], axis=1)
        step = grid.resolution_m / 2
        self.radii = np.arange(step, cfg.range_m + step, step)
        self._rays = self.dirs[:, None, :] * self.radii[None, :, None]  # (B, S, 2)
        self._occ = grid.occupied
        self._res = grid.resolution_m
        self._step = step
        # Lattice fast path: from a cell centre the cells a ray samples are fixed offsets, so a
        # scan is one gather into a padded occupancy array.
        pad = int(np.ceil(cfg.range_m / grid.resolution_m)) + 2
        occ_pad = np.pad(grid.occupied, pad, constant_values=True)
        self._pad = pad
        self._occ_pad_flat = occ_pad.ravel()
        self._pad_cols = occ_pad.shape[1]
        rel = self._rays / grid.resolution_m + 0.5
        dc = np.floor(rel[..., 0]).astype(np.int64)
        dr = np.floor(rel[..., 1]).astype(np.int64)
        self._offs = dr * self._pad_cols + dc  # (B, S)

    @property
    def angle_increment(self) -> float:
        return 2 * np.pi / self.cfg.n_beams

    def scan(
        self, origin: NDArray[np.float64], people: NDArray[np.float64], people_radius_m: float
    ) -> NDArray[np.float64]:
        """Ranges (n_beams,) in metres from ``origin``, against the grid and people."""
        return self.scan_both(origin, people, people_radius_m)[0]

    def scan_both(
        self, origin: NDArray[np.float64], people: NDArray[np.float64], people_radius_m: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(full ranges, static-only ranges): the second sees walls and obstacles only."""
        static = self.grid_ranges(origin)
        full = self.people_ranges(origin, people, people_radius_m, static)
        return full, static

    def grid_ranges(self, origin: NDArray[np.float64]) -> NDArray[np.float64]:
        """Ranges against walls, static obstacles and the boundary only."""
        rng = self.cfg.range_m
        origin = np.asarray(origin, dtype=float)
        cell = origin / self._res
        c0, r0 = np.floor(cell).astype(np.int64)
        rows, cols = self._occ.shape
        on_centre = np.allclose(cell - np.floor(cell), 0.5, atol=1e-9)
        if on_centre and 0 <= r0 < rows and 0 <= c0 < cols:
            base = (r0 + self._pad) * self._pad_cols + (c0 + self._pad)
            hit = self._occ_pad_flat[base + self._offs]
        else:
            pts = self._rays + origin
            c = np.floor(pts[..., 0] / self._res).astype(np.int64)
            r = np.floor(pts[..., 1] / self._res).astype(np.int64)
            outside = (c < 0) | (r < 0) | (c >= cols) | (r >= rows)
            np.clip(c, 0, cols - 1, out=c)
            np.clip(r, 0, rows - 1, out=r)
            hit = outside | self._occ[r, c]
        any_hit = hit.any(axis=1)
        first = np.argmax(hit, axis=1)
        return np.minimum(np.where(any_hit, self.radii[first] - self._step / 2, rng), rng)

    def people_ranges(
        self,
        origin: NDArray[np.float64],
        people: NDArray[np.float64],
        people_radius_m: float,
        ranges: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``ranges`` shortened where a beam hits a person's circle first."""
        rng = self.cfg.range_m
        origin = np.asarray(origin, dtype=float)
        people = np.asarray(people, dtype=float).reshape(-1, 2)
        if len(people) == 0:
            return np.minimum(ranges, rng)
        rel = people - origin
        dist = np.hypot(rel[:, 0], rel[:, 1])
        r = people_radius_m
        near = dist < rng + r
        if not near.any():
            return np.minimum(ranges, rng)
        ranges = ranges.copy()
        if (dist[near] <= r).any():  # the origin is inside a person: every beam reads 0
            return np.zeros_like(ranges)
        rel, dist = rel[near], dist[near]
        # Only the beams inside each person's angular half-width can hit it.
        inc = self.angle_increment
        n = self.cfg.n_beams
        bearing = np.arctan2(rel[:, 1], rel[:, 0])
        half = np.arcsin(np.minimum(1.0, r / dist))
        k = int(np.ceil(half.max() / inc)) + 1
        centre = np.round(bearing / inc).astype(np.int64)
        beams = (centre[:, None] + np.arange(-k, k + 1)[None, :]) % n  # (P, 2k+1)
        dirs = self.dirs[beams]  # (P, K, 2)
        t = (dirs * rel[:, None, :]).sum(axis=2)
        perp2 = (dist * dist)[:, None] - t * t
        disc = r * r - perp2
        ok = (disc >= 0) & (t > 0)
        hit = np.where(ok, t - np.sqrt(np.where(ok, disc, 0.0)), np.inf)
        np.minimum.at(ranges, beams.ravel(), hit.ravel())
        return np.minimum(ranges, rng)
