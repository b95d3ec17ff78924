"""The grouping_node executable's entry point: Ctrl-C and SIGTERM ask for a stop from its first
line on, before the node's module and its heavy imports load (:mod:`sango_msgs_py.stop`)."""

from sango_msgs_py import names
from sango_msgs_py.stop import launch


def main() -> int:
    return launch("sango_grouping_ros.grouping_node", "GroupingNode", names.GROUPING_NODE)


if __name__ == "__main__":
    raise SystemExit(main())
