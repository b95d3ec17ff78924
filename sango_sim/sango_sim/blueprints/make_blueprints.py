"""Draw the three shipped blueprints (the paper's example worlds) as PNG files.

Run ``python -m sango_sim.blueprints.make_blueprints`` to regenerate them. Black is wall,
white is floor; one pixel is 0.1 m at grid_scale 1 (a 400 x 300 image is a 40 x 30 m floor).
To add your own world, draw any PNG/JPEG the same way and pass ``--blueprint my.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

W, H = 400, 300
WALL = 4  # wall thickness in pixels (0.4 m)


def _canvas() -> np.ndarray:
    img = np.full((H, W), 255, dtype=np.uint8)
    img[:WALL, :] = img[-WALL:, :] = 0
    img[:, :WALL] = img[:, -WALL:] = 0
    return img


def _hline(
    img: np.ndarray, y: int, x0: int, x1: int, doors: tuple[int, ...] = (), door: int = 40
) -> None:
    img[y : y + WALL, x0:x1] = 0
    for d in doors:
        img[y : y + WALL, d : d + door] = 255


def _vline(
    img: np.ndarray, x: int, y0: int, y1: int, doors: tuple[int, ...] = (), door: int = 40
) -> None:
    img[y0:y1, x : x + WALL] = 0
    for d in doors:
        img[d : d + door, x : x + WALL] = 255


def world_1() -> np.ndarray:
    """Open hall with a few pillars and a low partition."""
    img = _canvas()
    for cx in (100, 200, 300):
        for cy in (90, 210):
            img[cy - 8 : cy + 8, cx - 8 : cx + 8] = 0
    _hline(img, 150, 150, 250)
    return img


def world_2() -> np.ndarray:
    """Four rooms joined by doors around a central hall."""
    img = _canvas()
    _vline(img, 130, 0, H, doors=(60, 200))
    _vline(img, 270, 0, H, doors=(60, 200))
    _hline(img, 148, 0, 130, doors=(45,))
    _hline(img, 148, 270, W, doors=(315,))
    return img


def world_3() -> np.ndarray:
    """Corridors: a ring corridor around two blocks, with cross passages."""
    img = _canvas()
    img[60:130, 60:180] = 0
    img[170:240, 60:180] = 0
    img[60:130, 220:340] = 0
    img[170:240, 220:340] = 0
    return img


def main(out_dir: Path | None = None) -> None:
    out = out_dir or Path(__file__).parent
    for name, fn in (("world-1", world_1), ("world-2", world_2), ("world-3", world_3)):
        Image.fromarray(fn()).save(out / f"{name}.png")
        print(out / f"{name}.png")


if __name__ == "__main__":
    main()
