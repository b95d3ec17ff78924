"""Path planning on occupancy grids."""

from .astar import astar, path_length
from .plan_grid import PlanGrid

__all__ = ["PlanGrid", "astar", "path_length"]
