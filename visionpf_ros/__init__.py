"""visionpf_ros: adaptive vision-based path following (Lapierre, Soetanto & Pascoal, ECC 2003).

``visionpf_ros.core`` holds the algorithms (no rclpy); ``visionpf_ros.nodes`` the ROS 2 shells.
"""
__version__ = "0.1.0"
