"""Simulator core (MOSANG/COG worlds, people, pseudo-LiDAR) and the sim node."""
