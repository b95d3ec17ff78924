"""People: placement, groups and the three motion models (noisy A*, Social Force, ORCA)."""

from .crowd import ASTAR, MODEL_NAMES, ORCA, SFM, Crowd

__all__ = ["ASTAR", "MODEL_NAMES", "ORCA", "SFM", "Crowd"]
