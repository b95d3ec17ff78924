"""DBSCAN grouping of people with group memory, and the grouping node.

The core here imports neither rclpy nor message types: `dbscan` (fast, scikit-learn's
partition) and its reference `dbscan_sklearn`, `GroupingConfig`, `Group` with
`point_in_group_space`, and `GroupTracker`, which keeps group ids stable over time.
"""

from sango_grouping.config import GroupingConfig, GroupingError
from sango_grouping.dbscan import dbscan, dbscan_sklearn
from sango_grouping.groups import Group, point_in_group_space
from sango_grouping.tracker import GroupTracker

__all__ = [
    "Group",
    "GroupTracker",
    "GroupingConfig",
    "GroupingError",
    "dbscan",
    "dbscan_sklearn",
    "point_in_group_space",
]
