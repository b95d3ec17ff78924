"""MOSANG: turn a blueprint image into an occupancy grid.

Pipeline: grey image -> rescale by ``grid_scale`` -> pixels darker than ``pixel_threshold`` are
wall -> drop wall specks under ``min_wall_area_cells`` -> dilate walls by ``dilation_cells`` ->
free pockets under ``min_free_area_m2`` become wall -> a one-cell BOUNDARY ring around it all.
One image pixel is one cell at ``grid_scale`` 1.
"""

from __future__ import annotations

import warnings
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..config import MAX_WORLD_CELLS, WorldConfig
from ..errors import BlueprintError
from .grid import BOUNDARY, FREE, WALL

SHIPPED = ("world-1", "world-2", "world-3")


def shipped_blueprint(name: str) -> Path:
    """Path of a blueprint shipped with the package (``world-1`` ... ``world-3``)."""
    if name not in SHIPPED:
        raise BlueprintError(f"unknown blueprint {name!r} (shipped: {', '.join(SHIPPED)})")
    return Path(str(resources.files("sango_sim") / "blueprints" / f"{name}.png"))


def resolve_blueprint(name_or_path: str) -> Path:
    """A shipped name or a file path."""
    if name_or_path in SHIPPED:
        return shipped_blueprint(name_or_path)
    return Path(name_or_path)


MAX_BLUEPRINT_PIXELS = MAX_WORLD_CELLS
"""The most pixels a blueprint image, or the grid it is rescaled to, may have: 5,000 x 5,000,
a 500 m square at 0.1 m cells. A few kilobytes of PNG can declare gigapixels; the grid, its
flow fields and its LiDAR tables take tens of bytes a cell."""


def _check_size(source: str, w: int, h: int, what: str) -> None:
    if w * h > MAX_BLUEPRINT_PIXELS:
        raise BlueprintError(
            f"{source}: {what} {w} x {h} is over the {MAX_BLUEPRINT_PIXELS:,} pixels a "
            "blueprint may have"
        )


def load_blueprint(path: str | Path) -> NDArray[np.uint8]:
    """Read an image as 8-bit grey; any failure is a BlueprintError naming the file.

    Transparent pixels count as white (floor, as on paper), and 16-bit grey is scaled to
    8 bits (not clipped). The size is checked before the pixels are decoded."""
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    if not p.is_file():
        raise BlueprintError(f"{p}: blueprint file not found")
    try:
        with warnings.catch_warnings():
            # PIL warns from 89 M pixels on, before the size check below refuses them
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(p)
        with img:
            _check_size(str(p), *img.size, "the image")
            img.load()
            if img.mode in ("I;16", "I;16L", "I;16B", "I;16N"):
                wide = np.asarray(img).astype(np.uint32)
                grey8 = ((wide * 255 + 32767) // 65535).astype(np.uint8)
                clear = img.info.get("transparency")
                if isinstance(clear, int):  # a tRNS grey level: those pixels are floor
                    grey8[wide == clear] = 255
                return _checked(p, grey8)
            if img.mode in ("RGBA", "LA", "PA") or "transparency" in img.info:
                rgba = img.convert("RGBA")
                floor = Image.new("RGBA", rgba.size, (255, 255, 255, 255))
                grey = Image.alpha_composite(floor, rgba).convert("L")
            else:
                grey = img.convert("L")
    except UnidentifiedImageError:
        raise BlueprintError(f"{p}: not an image PIL can read (PNG or JPEG expected)") from None
    except Image.DecompressionBombError:  # PIL's own limit, far above ours
        raise BlueprintError(
            f"{p}: the image is over the {MAX_BLUEPRINT_PIXELS:,} pixels a blueprint may have"
        ) from None
    except (OSError, SyntaxError, ValueError) as exc:
        raise BlueprintError(f"{p}: corrupt or truncated image ({exc})") from None
    return _checked(p, np.asarray(grey, dtype=np.uint8))


def _checked(p: Path, arr: NDArray[np.uint8]) -> NDArray[np.uint8]:
    if arr.ndim != 2 or arr.size == 0:
        raise BlueprintError(f"{p}: empty image")
    return arr


def _rescale(grey: NDArray[np.uint8], scale: float, source: str) -> NDArray[np.uint8]:
    if scale == 1.0:
        return grey
    from PIL import Image

    h, w = grey.shape
    nw, nh = max(1, round(w * scale)), max(1, round(h * scale))
    _check_size(source, nw, nh, f"rescaled by world.grid_scale {scale}, the grid")
    img = Image.fromarray(grey).resize((nw, nh), Image.Resampling.BILINEAR)
    return np.asarray(img, dtype=np.uint8)


def blueprint_to_cells(
    grey: NDArray[np.uint8], cfg: WorldConfig, source: str = "<image>"
) -> NDArray[np.int8]:
    """Cells (row 0 at the bottom) from a grey image (row 0 at the top, as images are)."""
    img = _rescale(np.asarray(grey, dtype=np.uint8), cfg.grid_scale, source)
    wall = img < cfg.pixel_threshold
    if cfg.min_wall_area_cells > 0 and wall.any():
        labels, n = ndimage.label(wall, structure=np.ones((3, 3), dtype=bool))
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        keep = sizes >= cfg.min_wall_area_cells
        keep[0] = False
        wall = keep[labels]
    if cfg.dilation_cells > 0 and wall.any():
        wall = ndimage.binary_dilation(
            wall, structure=np.ones((3, 3), dtype=bool), iterations=cfg.dilation_cells
        )
    # The boundary ring is added before the pocket filter, so pockets touching the edge count.
    cells = np.full((img.shape[0] + 2, img.shape[1] + 2), BOUNDARY, dtype=np.int8)
    cells[1:-1, 1:-1] = np.where(wall, WALL, FREE)
    free = cells == FREE
    min_cells = cfg.min_free_area_m2 / cfg.resolution_m**2
    labels, n = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    if n == 0:
        raise BlueprintError(
            f"{source}: the blueprint is all wall at pixel_threshold "
            f"{cfg.pixel_threshold} (no free cell)"
        )
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    small = sizes < min_cells
    small[0] = False
    cells[small[labels]] = WALL
    if not (cells == FREE).any():
        raise BlueprintError(
            f"{source}: no free region of at least {cfg.min_free_area_m2:g} m^2 "
            f"(world.min_free_area_m2) after dilation"
        )
    return np.ascontiguousarray(cells[::-1])
