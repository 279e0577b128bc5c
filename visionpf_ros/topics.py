# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Every topic name of the package, in one place (docs: README, "Topics and message types").

Names are relative, as ROS nodes' names should be: in the root namespace they resolve to
``/camera/image_raw`` and so on, under ``__ns:=/robot1`` to ``/robot1/camera/image_raw``,
and every one can be remapped. ``CLOCK`` is absolute because rclpy's time source
subscribes to ``/clock``.
"""
from __future__ import annotations

IMAGE = "camera/image_raw"               # sensor_msgs/Image
CAMERA_INFO = "camera/camera_info"       # sensor_msgs/CameraInfo
LINE_FEATURES = "line_features"          # geometry_msgs/PointStamped: rho, theta, confidence
DETECTOR_DEBUG_IMAGE = "line_detector/debug_image"  # sensor_msgs/Image, bgr8
ODOM = "odom"                            # nav_msgs/Odometry
WHEEL_TORQUES = "wheel_torques"          # std_msgs/Float64MultiArray [tau_left, tau_right]
CMD_VEL = "cmd_vel"                      # geometry_msgs/TwistStamped
CONTROLLER_STATE = "controller/state"    # sensor_msgs/JointState, labelled scalars
GROUND_TRUTH_POSE = "sim/ground_truth/pose"                    # geometry_msgs/PoseStamped
GROUND_TRUTH_FEATURES = "sim/ground_truth/line_features"       # geometry_msgs/PointStamped
GROUND_TRUTH_PATH_ERROR = "sim/ground_truth/path_error"        # PointStamped: d, heading, s
CURVE_FEATURES = "curve_features"  # TwistWithCovarianceStamped: rho, theta, curvature, conf.
# sensor_msgs/Range: arc length from the reference point to the tape's visible end; +inf
# when the tape runs on out of view (REP 117), max_range = the visible length ahead
TAPE_END = "tape_end"
# nav_msgs/Path in base_link: the tape in view, reference point to far end, yaw = tangent's
TAPE_PATH = "tape_path"
# image_transport's convention: the compressed stream beside the raw one
IMAGE_COMPRESSED = "camera/image_raw/compressed"  # sensor_msgs/CompressedImage
CLOCK = "/clock"                         # rosgraph_msgs/Clock
# Absolute like diagnostic_updater's: rqt_robot_monitor and aggregators read the root topic;
# status names carry the node's namespace.
DIAGNOSTICS = "/diagnostics"             # diagnostic_msgs/DiagnosticArray, ~1 Hz per node
MARKERS_ODOM = "visualizer/markers/odom"    # visualization_msgs/MarkerArray, frame odom
MARKERS_WORLD = "visualizer/markers/world"  # visualization_msgs/MarkerArray, frame world

# what the recorder records by default: topic -> full type name
RECORDED: dict[str, str] = {
    IMAGE: "sensor_msgs/msg/Image",
    CAMERA_INFO: "sensor_msgs/msg/CameraInfo",
    LINE_FEATURES: "geometry_msgs/msg/PointStamped",
    DETECTOR_DEBUG_IMAGE: "sensor_msgs/msg/Image",  # only with publish_debug_image
    ODOM: "nav_msgs/msg/Odometry",
    WHEEL_TORQUES: "std_msgs/msg/Float64MultiArray",
    CMD_VEL: "geometry_msgs/msg/TwistStamped",
    CONTROLLER_STATE: "sensor_msgs/msg/JointState",
    GROUND_TRUTH_POSE: "geometry_msgs/msg/PoseStamped",
    GROUND_TRUTH_FEATURES: "geometry_msgs/msg/PointStamped",
    GROUND_TRUTH_PATH_ERROR: "geometry_msgs/msg/PointStamped",
    CURVE_FEATURES: "geometry_msgs/msg/TwistWithCovarianceStamped",
    TAPE_END: "sensor_msgs/msg/Range",  # with detector_pipeline: floor
    TAPE_PATH: "nav_msgs/msg/Path",     # with detector_pipeline: floor
    CLOCK: "rosgraph_msgs/msg/Clock",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    MARKERS_ODOM: "visualization_msgs/msg/MarkerArray",
    MARKERS_WORLD: "visualization_msgs/msg/MarkerArray",
}


def absolute(name: str, namespace: str = "/") -> str:
    """``name`` resolved in ``namespace`` without remapping (what bags and plots use)."""
    if name.startswith("/"):
        return name
    return f"{namespace.rstrip('/')}/{name}"
