"""Draw a blueprint no shipped model trained on: an L-shaped hall with a pillar row and a
narrow passage (the training mix is world-1..3 as env-1..3). Black wall, white floor, one
pixel 0.1 m at grid scale 1.

Usage: .venv/bin/python docs/results/unseen/make_unseen.py   (writes unseen.png beside it)
"""

from pathlib import Path

import numpy as np
from PIL import Image

W, H, WALL = 360, 300, 4


def unseen() -> np.ndarray:
    img = np.full((H, W), 255, dtype=np.uint8)
    img[:WALL, :] = img[-WALL:, :] = 0
    img[:, :WALL] = img[:, -WALL:] = 0
    img[:170, 200:] = 0  # the L: the top-right block is solid
    img[170 : 170 + WALL, 200:] = 0
    for cx in (60, 120, 180):  # a row of pillars across the lower hall
        img[215:231, cx - 8 : cx + 8] = 0
    img[60:64, 60:200] = 0  # a partition in the upper arm, leaving a 1.2 m passage...
    img[60:150, 140:144] = 0  # ...and a wall that makes a narrow corner
    img[138:150, 140:144] = 255
    return img


if __name__ == "__main__":
    out = Path(__file__).with_name("unseen.png")
    Image.fromarray(unseen()).save(out)
    print(out)
