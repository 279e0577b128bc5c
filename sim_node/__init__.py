"""The simulator: pymunk physics and downward-camera rendering (ROS-free) beside its ROS 2 node.

Not robot software: nothing in ``visionpf_ros`` imports this package.
"""
