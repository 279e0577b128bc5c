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
visualizer: 3D markers of the run in two fixed frames (``ros2 run visionpf_ros visualizer``).

Subscribes to what the other nodes already publish (``odom``, ``line_features``,
``controller/state``, and, with the simulator, ``sim/ground_truth/pose`` and
``sim/ground_truth/line_features``) and publishes, every ``publish_period`` of the node's
clock, a ``visualization_msgs/MarkerArray`` on ``visualizer/markers/odom`` (frame ``odom``,
poses from odometry) and on ``visualizer/markers/world`` (frame ``world``, the simulator's
ground truth; only once a true pose arrived); the trace, the one long marker, only every
``trace_period`` (a viewer keeps a marker until it is replaced). The geometry is ROS-free
(``visionpf_ros.core.viz.scene``). A separate node, so that the 100 Hz control path and the
per-frame detection path do no drawing; without it nothing else changes.

Each marker carries its own fixed frame (no tf2 on PyPI): in RViz or Foxglove set the fixed
frame to ``odom`` or ``world``. Health: ``/diagnostics``. See docs/ros_interfaces.md.
"""
from __future__ import annotations

import math
from typing import Any, Optional

from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from visionpf_ros import topics
from visionpf_ros.core.geometry.camera import CameraMount
from visionpf_ros.core.monitoring.health import Status, VisualizerHealth
from visionpf_ros.core.viz.scene import (DESIRED_PATH, NAMESPACES, VISUALIZER_PARAMETERS,
                                         TRACE, ConvertedTrace, Periodic, Pose2D,
                                         PoseHistory, SceneInput, Trace, VisualizerConfig,
                                         line_from_features, scene_shapes, yaw_from_quaternion)
from visionpf_ros.nodes.diagnostics import NodeDiagnostics, hardware_id, status_name
from visionpf_ros.nodes.cdr_messages import marker_array_cdr, point_cdr
from visionpf_ros.nodes.messages import line_features_of, stamp_ns, subscribe_fields
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.nodes.runner import run_node

ODOM_FRAME, WORLD_FRAME = "odom", "world"
ODOM_NAMESPACES = tuple(ns for ns in NAMESPACES if ns != DESIRED_PATH)


def _pose(f: tuple) -> Pose2D:
    """Return the pose of cdr_fields' (stamp_ns, px, py, pz, qx, qy, qz, qw, ...)."""
    return Pose2D(f[1], f[2], yaw_from_quaternion(*f[4:8]))


class _FrameView:
    """What one fixed frame knows: stamped poses and the trace."""

    def __init__(self, config: VisualizerConfig) -> None:
        self.poses = PoseHistory()
        self.trace = Trace(config.trace_step, config.trace_max_points)
        self.trace_points = ConvertedTrace(point_cdr)  # each point serialized once
        self._last_stamp = -1

    def add(self, stamp_ns: int, pose: Pose2D) -> None:
        if stamp_ns < self._last_stamp:
            self.trace.clear()  # time went backwards: a new run
        self._last_stamp = stamp_ns
        self.poses.add(stamp_ns, pose)
        self.trace.add(pose.x, pose.y)


class VisualizerNode(Node):
    """Markers of the detected, predicted and desired lines, trace, footprint, approach."""

    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("node_name", "visualizer")
        super().__init__(**node_kwargs)
        self._params = NodeParameters(self, VISUALIZER_PARAMETERS, self._on_change)
        config = self._params.config
        self._views = {ODOM_FRAME: _FrameView(config), WORLD_FRAME: _FrameView(config)}
        self._features: Optional[tuple[int, float, float]] = None   # stamp, rho, theta
        self._true_features: Optional[tuple[int, float, float]] = None
        self._state: Optional[tuple[int, float, float, float]] = None  # stamp, rho, theta, e
        self._state_index: dict[str, int] = {}
        qos = QoSProfile(depth=10)
        subscribe_fields(self, Odometry, topics.ODOM, self._on_odom, qos)
        subscribe_fields(self, PoseStamped, topics.GROUND_TRUTH_POSE, self._on_true_pose, qos)
        self.create_subscription(PointStamped, topics.LINE_FEATURES, self._on_features, qos)
        self.create_subscription(PointStamped, topics.GROUND_TRUTH_FEATURES,
                                 self._on_true_features, qos)
        subscribe_fields(self, JointState, topics.CONTROLLER_STATE, self._on_state, qos)
        self._pubs = {ODOM_FRAME: self.create_publisher(MarkerArray, topics.MARKERS_ODOM, 5),
                      WORLD_FRAME: self.create_publisher(MarkerArray, topics.MARKERS_WORLD, 5)}
        self.create_timer(config.publish_period, self._publish)
        self._trace_due = Periodic(round(config.trace_period * 1e9))  # arrays with the trace
        self._health = VisualizerHealth((ODOM_FRAME, WORLD_FRAME))
        self._diagnostics = NodeDiagnostics(self, lambda _now: [self._status()])

    def _status(self) -> Status:
        return self._health.status(status_name(self, "markers"), hardware_id(self))

    def _on_change(self, config: VisualizerConfig, changed: frozenset[str]) -> None:
        if "trace_step" in changed:
            for view in self._views.values():
                view.trace.step = config.trace_step

    # ---- inputs ------------------------------------------------------------------------
    def _on_odom(self, f: tuple) -> None:  # cdr_fields.odometry
        self._health.received("odometry")
        self._views[ODOM_FRAME].add(f[0], _pose(f))

    def _on_true_pose(self, f: tuple) -> None:  # cdr_fields.pose_stamped
        self._health.received("ground truth pose")
        self._views[WORLD_FRAME].add(f[0], _pose(f))

    @staticmethod
    def _valid(msg: PointStamped) -> Optional[tuple[int, float, float]]:
        features = line_features_of(msg)
        if features.found:
            return stamp_ns(msg.header.stamp), features.rho, features.theta
        return None

    def _on_features(self, msg: PointStamped) -> None:
        self._health.received("line features")
        self._features = self._valid(msg)  # no line: the marker goes away

    def _on_true_features(self, msg: PointStamped) -> None:
        self._health.received("ground truth features")
        self._true_features = self._valid(msg)

    def _on_state(self, f: tuple) -> None:  # cdr_fields.joint_state: stamp, names, positions
        self._health.received("controller state")
        stamp, names, positions = f
        if len(self._state_index) != len(names):
            self._state_index = {n: i for i, n in enumerate(names)}
        idx = self._state_index
        try:
            rho, theta, e = (positions[idx[k]] for k in ("rho", "theta", "e"))
        except (KeyError, IndexError):
            return
        self._state = (stamp, rho, theta, e)

    # ---- output ------------------------------------------------------------------------
    def scene(self, frame: str) -> SceneInput:
        """Return what the markers of ``frame`` are drawn from now."""
        config = self._params.config
        view = self._views[frame]
        pose = view.poses.latest
        detected = detected_from = predicted = desired = e = None
        if self._features is not None:
            stamp, rho, theta = self._features
            detected_from = view.poses.at(stamp)
            if detected_from is not None:
                detected = line_from_features(detected_from, rho, theta, config.mount)
        if self._state is not None and pose is not None:
            stamp, rho, theta, e = self._state
            at = view.poses.at(stamp) or pose
            if math.isfinite(rho) and math.isfinite(theta):
                predicted = line_from_features(at, rho, theta,
                                               CameraMount(height=config.camera_height))
        if frame == WORLD_FRAME and self._true_features is not None:
            stamp, rho, theta = self._true_features
            at = view.poses.at(stamp)
            if at is not None:
                desired = line_from_features(at, rho, theta, config.mount)
        return SceneInput(pose, view.trace.points, detected, detected_from, predicted, desired,
                          e)

    def _publish(self) -> None:
        now = self.get_clock().now()
        stamp, config = now.to_msg(), self._params.config
        with_trace = self._trace_due(now.nanoseconds)
        for frame, namespaces in ((ODOM_FRAME, ODOM_NAMESPACES), (WORLD_FRAME, NAMESPACES)):
            view = self._views[frame]
            if view.poses.latest is not None:
                shapes = scene_shapes(self.scene(frame), config,
                                      [ns for ns in namespaces if with_trace or ns != TRACE])
                self._pubs[frame].publish(marker_array_cdr([(  # serialized: cdr_messages
                    s, view.trace_points.of(view.trace) if s.ns == TRACE else None)
                    for s in shapes], frame, stamp))
                self._health.published(frame)


def main(args: list[str] | None = None) -> int:
    """Run the visualizer until Ctrl-C or SIGTERM."""
    return run_node(VisualizerNode, "visualizer", args)


if __name__ == "__main__":
    raise SystemExit(main())
