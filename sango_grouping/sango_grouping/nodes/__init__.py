"""ROS 2 node of the grouping package: ``grouping_node`` (see :mod:`.grouping_node`)."""
