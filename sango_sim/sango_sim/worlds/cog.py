"""COG: an open hall of 1 m cells with square static obstacles placed at random."""

from __future__ import annotations

import numpy as np

from .. import kernels
from ..config import WorldConfig
from ..errors import PlacementError
from .grid import BOUNDARY, FREE, STATIC


def build_cog_cells(cfg: WorldConfig, rng: np.random.Generator) -> np.ndarray:
    """Cells of a COG hall: a boundary ring, free floor, ``n_static`` squares.

    A square is only kept if the free floor stays one 8-connected region, so every free cell
    (and so every start and goal) is reachable from every other.
    """
    cols = round(cfg.width_m / cfg.resolution_m) + 2
    rows = round(cfg.height_m / cfg.resolution_m) + 2
    cells = np.full((rows, cols), FREE, dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = BOUNDARY
    s = cfg.static_size_cells
    placed, tries = 0, 0
    max_tries = 50 * cfg.n_static + 100
    while placed < cfg.n_static:
        tries += 1
        if tries > max_tries:
            raise PlacementError(
                f"world.n_static: placed only {placed} of {cfg.n_static} static obstacles "
                f"in a {cfg.width_m:g} x {cfg.height_m:g} m hall; lower n_static"
            )
        r = int(rng.integers(1, rows - 1 - s + 1))
        c = int(rng.integers(1, cols - 1 - s + 1))
        # Free under the square, and the floor still one region with it placed:
        if not kernels.one_free_region(cells, r, c, s, FREE):
            continue
        cells[r : r + s, c : c + s] = STATIC
        placed += 1
    return cells
