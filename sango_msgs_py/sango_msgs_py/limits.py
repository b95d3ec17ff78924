"""Bounds on what a decoded message may hold, beyond being finite.

Messages come from outside the node (another graph, a bag, a hand-written publisher), and a
finite value can still make a node allocate without end or overflow (a range of 1e9 m sizes
the policy node's LiDAR tables, a person id of 2**31 its dense arrays, a position of 1e308 a
cell index). Each bound is far above what this project's own graph sends, so the graph's
messages always pass; the decoders refuse anything past one with a MessageError naming it.
"""

from __future__ import annotations

from sango_sim.config import MAX_BEAMS, MAX_PEOPLE, MAX_RANGE_M, MAX_WORLD_CELLS

from .errors import MessageError

MAX_COORD_M = 1.0e6
"""Positions (the robot, the goal, people, group centroids and hulls), in metres from the map
origin: a thousand kilometres."""
MAX_SPEED_MPS = 1.0e3
"""Velocities of the robot and of people, in m/s."""
MAX_RADIUS_M = 1.0e3
"""A person's or a group's radius, in metres."""
MAX_PERSON_ID = 100_000
"""Person ids (an obstacles cloud's ``id``, a group's member ids): the policy and grouping
nodes index arrays with them."""
MAX_CLOUD_PEOPLE = 2 * MAX_PEOPLE
"""Rows of an obstacles cloud: twice the most people a simulated world may hold. The grouping
node's DBSCAN over the people near the robot needs memory growing with their square."""
MAX_SCAN_BEAMS = MAX_BEAMS
"""Beams of a scan: the most the simulator's LiDAR may have."""
MAX_SCAN_RANGE_M = MAX_RANGE_M
"""A scan's ``range_max``: the longest range the simulator's LiDAR may have."""
MAX_MAP_CELLS = MAX_WORLD_CELLS
"""Cells of a map: the most a simulated world may have."""


def check_xy(what: str, x: float, y: float) -> None:
    """MessageError unless the point is finite and within :data:`MAX_COORD_M` of the origin
    on both axes."""
    if not (abs(x) <= MAX_COORD_M and abs(y) <= MAX_COORD_M):  # False for NaN too
        raise MessageError(
            f"{what}: position ({x}, {y}) is not finite or over {MAX_COORD_M:g} m from the origin"
        )
