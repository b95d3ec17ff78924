"""Frames as in the paper: agent green star, goal red cross, static obstacles blue squares,
people magenta circles, current groups cyan, previous-step groups dark green."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import SimError
from ..worlds.grid import BOUNDARY, STATIC, WALL


class GroupShape(Protocol):
    """What the renderer needs of a group (sango_grouping.Group satisfies it)."""

    hull: NDArray[np.float64]
    centroid: tuple[float, float]
    radius_m: float


class Renderer:
    """Draws a Simulator's current state; ``mode`` is ``rgb_array`` or ``human``."""

    def __init__(self, mode: str = "rgb_array", dpi: int = 80) -> None:
        if mode not in ("rgb_array", "human"):
            raise ValueError(f"render mode must be rgb_array or human, got {mode!r}")
        import matplotlib

        if mode == "rgb_array":
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self.plt = plt
        self.mode = mode
        self.dpi = dpi
        self.fig: Any = None

    def draw(
        self,
        sim: object,
        groups: Sequence[GroupShape] = (),
        previous_groups: Sequence[GroupShape] = (),
        title: str = "",
    ) -> NDArray[np.uint8] | None:
        from matplotlib.patches import Circle, Polygon

        grid = sim.grid  # type: ignore[attr-defined]
        if self.fig is None:
            w, h = grid.width_m, grid.height_m
            scale = 7.0 / max(w, h)
            self.fig = self.plt.figure(
                figsize=(max(3.0, w * scale), max(3.0, h * scale)), dpi=self.dpi
            )
        fig = self.fig
        fig.clf()
        ax = fig.add_axes((0.02, 0.02, 0.96, 0.9))
        img = np.ones((*grid.cells.shape, 3))
        img[grid.cells == WALL] = (0.25, 0.25, 0.25)
        img[grid.cells == BOUNDARY] = (0.0, 0.0, 0.0)
        img[grid.cells == STATIC] = (0.2, 0.35, 0.9)
        ax.imshow(
            img,
            origin="lower",
            extent=(0, grid.width_m, 0, grid.height_m),
            interpolation="nearest",
        )
        for style, gs in (("darkgreen", previous_groups), ("cyan", groups)):
            for g in gs:
                if len(g.hull) >= 3:
                    ax.add_patch(Polygon(g.hull, closed=True, fill=False, ec=style, lw=2))
                ax.add_patch(
                    Circle(g.centroid, g.radius_m + 0.5, fill=False, ec=style, lw=1.5, ls="--")
                )
        crowd = sim.crowd  # type: ignore[attr-defined]
        for p in crowd.pos:
            ax.add_patch(Circle(tuple(p), crowd.radius_m, color="magenta", alpha=0.85))
        trail = np.asarray(sim.trail)  # type: ignore[attr-defined]
        ax.plot(trail[:, 0], trail[:, 1], "-", color="green", lw=1, alpha=0.6)
        ax.plot(*sim.goal_xy, "x", color="red", ms=12, mew=3)  # type: ignore[attr-defined]
        ax.plot(*sim.agent_xy, "*", color="green", ms=16)  # type: ignore[attr-defined]
        ax.set_xlim(0, grid.width_m)
        ax.set_ylim(0, grid.height_m)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(title or f"t = {sim.t}", fontsize=9)  # type: ignore[attr-defined]
        if self.mode == "human":
            self.plt.pause(0.001)
            return None
        fig.canvas.draw()
        buf = np.asarray(fig.canvas.buffer_rgba())[..., :3]
        return buf.copy()

    def close(self) -> None:
        if self.fig is not None:
            self.plt.close(self.fig)
            self.fig = None


def save_animation(frames: list[Any], out: str | Path, fps: int = 8) -> Path:
    """Write frames to ``.gif`` or ``.mp4``; the suffix picks the format."""
    import imageio.v2 as imageio

    p = Path(out)
    suffix = p.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise SimError(f"{p}: output must end in .gif or .mp4")
    if not frames:
        raise SimError(f"{p}: no frames to write")
    if p.parent and not p.parent.exists():
        raise SimError(f"{p}: directory {p.parent} does not exist")
    if suffix == ".gif":
        imageio.mimsave(p, frames, duration=1000 / fps, loop=0)
    else:
        try:
            imageio.mimsave(p, frames, fps=fps)
        except Exception as exc:  # imageio raises plugin-specific errors for missing ffmpeg
            raise SimError(f"{p}: cannot write MP4 ({exc}); use .gif") from None
    return p
