"""Topic, service and frame names of the SANGO graph (docs/ROS.md), all relative.

Relative names resolve under the node's namespace, so ``--ros-args -r __ns:=/robot1`` or a
remapping moves a whole graph without code changes. ``~/`` names are private to one node.
"""

from __future__ import annotations

# Topics (docs/ROS.md).
SCAN = "scan"
ODOM = "odom"
GOAL_POSE = "goal_pose"
MAP = "map"
OBSTACLES = "obstacles"
GROUPS = "groups"
GROUP_MARKERS = "groups/markers"
CMD_MOVE = "cmd_move"
# Extensions of the contract table (documented in docs/ROS.md).
CMD_MOVE_STAMP = "cmd_move/stamp"
"""std_msgs/Header echoing the stamp of the step a cmd_move answers (latency tracing)."""
CMD_VEL = "cmd_vel"
EPISODE = "episode"
"""std_msgs/String, JSON: the outcome and metrics of each finished episode."""
CLOCK = "/clock"
"""rosgraph_msgs/Clock with the simulated time (absolute by ROS convention)."""

# Private names of the sim node (resolve to /<ns>/sim_node/...).
RESET_SERVICE = "~/reset"
PAUSE_SERVICE = "~/pause"
LOOP_STATS = "~/loop_stats"
MATCHED_SERVICE = "~/matched"
"""std_srvs/Trigger on every node: its reply's message is JSON, ``{"publishers": {topic: the
subscriptions matched}, "subscriptions": {topic: the publishers matched}}``, each endpoint's
own end of each match (runtime.matched_counts)."""

# Default node names (the executables' names).
SIM_NODE = "sim_node"
GROUPING_NODE = "grouping_node"
POLICY_NODE = "policy_node"
SIM_LOOP_STATS = f"/{SIM_NODE}/{LOOP_STATS.removeprefix('~/')}"
"""The sim node's ``LOOP_STATS`` by its full name (``/sim_node/loop_stats``)."""

# Frames.
MAP_FRAME = "map"
BASE_FRAME = "base_link"
