"""Pseudo-LiDAR: rays against the occupancy grid and against people as circles (compiled)."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from .. import kernels
from ..config import LidarConfig
from ..worlds.grid import GridMap

STATIC_CACHE_SCANS = 256
"""Static scans a Lidar keeps (:meth:`Lidar.grid_ranges`): 2.8 KB each at 360 beams."""


def _point(xy: NDArray[np.float64]) -> tuple[float, float]:
    """A point as two floats (any 2-element array or sequence)."""
    if isinstance(xy, np.ndarray) and xy.shape == (2,):
        return float(xy[0]), float(xy[1])
    x, y = (float(v) for v in np.asarray(xy, dtype=float).reshape(2))
    return x, y


class Lidar:
    """``n_beams`` rays over 2*pi starting at angle 0 (the +x axis), counter-clockwise.

    Grid hits are found by sampling each ray every half cell (free space known to be clear is
    skipped): a range is exact to within half a cell. Circle hits are analytic. Ranges beyond
    ``range_m`` read ``range_m``.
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
        self._occ = np.ascontiguousarray(grid.occupied)
        self._res = grid.resolution_m
        self._clear = self._clear_samples(grid, self.radii)
        self._static: OrderedDict[tuple[float, float], NDArray[np.float64]] = OrderedDict()

    @staticmethod
    def _clear_samples(grid: GridMap, radii: NDArray[np.float64]) -> NDArray[np.int16]:
        """Per cell, the samples a ray may skip from any point of it (see kernels.grid_ranges).

        The distance from a cell to the nearest occupied cell or outside of the grid (a ring
        of occupied cells around it), square to square, is the centre distance from the cell
        to the nearest cell touching one: from a point of the cell, every sample closer than
        that is free. Samples k steps ahead with k < ceil(distance / step) are, so the next one
        to test is that many ahead (at least 1). The distance loses a nanometre against the
        rounding of sample coordinates; the skip is capped where int16 ends (any smaller skip
        gives the same ranges, only slower)."""
        res = grid.resolution_m
        ring = np.pad(grid.occupied, 1, constant_values=True)
        touching = ndimage.binary_dilation(ring, structure=np.ones((3, 3), dtype=bool))
        gap = ndimage.distance_transform_edt(~touching)[1:-1, 1:-1] * res - 1e-9
        step = radii[1] - radii[0] if len(radii) > 1 else radii[0]
        skip = np.clip(np.ceil(gap / step), 1, np.iinfo(np.int16).max)
        return np.ascontiguousarray(skip.astype(np.int16))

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
        """Ranges against walls, static obstacles and the boundary only (a new array).

        They depend on nothing but the origin, and a robot on king moves often comes back to
        a point it was at (it waits, is blocked, turns back), so the last STATIC_CACHE_SCANS
        origins' ranges are kept; a repeat costs a copy instead of casting every ray."""
        x, y = _point(origin)
        key = (x, y)  # equal keys (0.0 == -0.0) cast equal rays
        ranges = self._static.get(key)
        if ranges is None:
            ranges = kernels.grid_ranges(
                x, y, self.dirs, self.radii, self._occ, self._clear, self._res, self.cfg.range_m
            )
            ranges.flags.writeable = False
            self._static[key] = ranges
            if len(self._static) > STATIC_CACHE_SCANS:
                self._static.popitem(last=False)
        else:
            self._static.move_to_end(key)
        return ranges.copy()

    def people_ranges(
        self,
        origin: NDArray[np.float64],
        people: NDArray[np.float64],
        people_radius_m: float,
        ranges: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``ranges`` shortened where a beam hits a person's circle first (0 everywhere when
        the origin is inside a person); only beams within a person's angular half-width are
        tested."""
        x, y = _point(origin)
        if (
            isinstance(people, np.ndarray)
            and people.dtype == np.float64
            and people.shape[1:] == (2,)
        ):
            pts = np.ascontiguousarray(people)  # the simulator's own (n, 2) positions
        else:
            pts = np.ascontiguousarray(np.asarray(people, dtype=float).reshape(-1, 2))
        out = np.empty(len(self.dirs))
        kernels.people_ranges(
            x,
            y,
            pts,
            float(people_radius_m),
            self.dirs,
            self.cfg.range_m,
            np.asarray(ranges, dtype=float),
            out,
        )
        return out
