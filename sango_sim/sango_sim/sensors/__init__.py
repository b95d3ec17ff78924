"""Pseudo-LiDAR and the local view."""

from .lidar import Lidar

__all__ = ["Lidar"]
