"""ROS 2 node of the policy package: ``policy_node`` (see :mod:`.policy_node`)."""
