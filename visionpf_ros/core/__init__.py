"""ROS-free algorithms: camera model, interaction matrix, approach angle, control laws,
feature predictor and a reference plant. Nothing here imports rclpy."""
