"""The ``monitor`` ROS 2 node: a thin adapter over the monitor core."""
