"""King's moves in the paper's order (docs/ROS.md, cmd_move): 0 up ... 8 stay."""

import numpy as np
from numpy.typing import NDArray

ACTION_NAMES: tuple[str, ...] = (
    "up",
    "down",
    "left",
    "right",
    "right-up",
    "left-up",
    "right-down",
    "left-down",
    "stay",
)
N_ACTIONS = len(ACTION_NAMES)
STAY = 8

#: (dx, dy) in cells for every action; +x right, +y up.
KING_MOVES: NDArray[np.int64] = np.array(
    [[0, 1], [0, -1], [-1, 0], [1, 0], [1, 1], [-1, 1], [1, -1], [-1, -1], [0, 0]],
    dtype=np.int64,
)


def move_delta(action: int) -> NDArray[np.int64]:
    """Cell offset (dx, dy) of a king move; raises ValueError for anything outside 0..8."""
    if not (isinstance(action, int | np.integer)) or not 0 <= int(action) < N_ACTIONS:
        raise ValueError(f"action must be an int in 0..{N_ACTIONS - 1}, got {action!r}")
    return KING_MOVES[int(action)]


def action_towards(dx: float, dy: float) -> int:
    """The king move whose direction is closest to (dx, dy); STAY for a zero vector."""
    if dx == 0 and dy == 0:
        return STAY
    dirs = KING_MOVES[:8].astype(float)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    v = np.array([dx, dy], dtype=float)
    return int(np.argmax(dirs @ (v / np.linalg.norm(v))))
