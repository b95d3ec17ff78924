"""matplotlib rendering of a simulator state (imported lazily by users)."""

from .render import GroupShape, Renderer, save_animation

__all__ = ["GroupShape", "Renderer", "save_animation"]
