"""Static worlds: occupancy grids from blueprints (MOSANG) or open halls (COG)."""

from .blueprint import blueprint_to_cells, load_blueprint, shipped_blueprint
from .cog import build_cog_cells
from .grid import BOUNDARY, FREE, STATIC, WALL, GridMap

__all__ = [
    "BOUNDARY",
    "FREE",
    "STATIC",
    "WALL",
    "GridMap",
    "blueprint_to_cells",
    "build_cog_cells",
    "load_blueprint",
    "shipped_blueprint",
]
