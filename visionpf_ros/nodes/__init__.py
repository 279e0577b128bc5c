"""ROS 2 nodes: thin shells that convert messages, hold parameters and timers, and call the core."""
