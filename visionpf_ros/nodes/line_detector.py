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
line_detector: sensor_msgs/Image + CameraInfo in, the tape's image-plane features out.

Subscribes ``camera/image_raw`` (or its ``/compressed``), ``camera/camera_info`` and, for a
tilted mount's tape memory, ``odom``; publishes per image, with its header: ``tape_end``,
``tape_path``, ``curve_features`` (``curvature_enabled``), then ``line_features`` (no line: NaN,
NaN, 0); optional ``~/debug_image`` (bgr8, drawn while subscribed). Layouts: ``nodes.messages``,
``cdr_messages``; frames: docs/line_detector.md; late frames: ``core.vision.frame_order``.
"""
from __future__ import annotations

import os
import time
from typing import Any

from geometry_msgs.msg import PointStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry, Path
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image, Range

from visionpf_ros import topics
from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.monitoring.health import DetectorHealth, Status, StatusBuilder
from visionpf_ros.core.vision import detector_hints as hints
from visionpf_ros.core.vision.detector_input import CameraInput, FrameInput
from visionpf_ros.core.vision.feature_pipeline import (NODE_PARAMETERS, FeaturePipeline,
                                                       NodeSettings)
from visionpf_ros.core.vision.features import Features
from visionpf_ros.core.vision.frame_order import FrameOrder, Order
from visionpf_ros.nodes.cdr_messages import (image_cdr, line_features_cdr, tape_end_cdr,
                                             tape_path_cdr)
from visionpf_ros.nodes.diagnostics import NodeDiagnostics, Warnings, hardware_id, status_name
from visionpf_ros.nodes.messages import (ImageFields, curve_features_msg, image_header,
                                         odometry_twist, stamp_seconds, subscribe_camera)
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.nodes.runner import run_node

__all__ = ["NODE_PARAMETERS", "LineDetectorNode", "main"]

DEBUG_IMAGE = "~/debug_image"  # private: follows a node rename


class LineDetectorNode(Node):
    """Thin shell around :class:`visionpf_ros.core.vision.feature_pipeline.FeaturePipeline`."""

    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("node_name", "line_detector")
        super().__init__(**node_kwargs)
        self._warnings = Warnings(self, hints.WARN_PERIOD)
        self._warn = self._warnings.warn
        self._params = NodeParameters(self, NODE_PARAMETERS, self._on_change)
        self._pipeline = FeaturePipeline(self._params.config)
        self._warn("parameters", self._pipeline.notice)  # e.g. parameters that mean nothing now
        settings = self._pipeline.settings
        self._order = FrameOrder()
        self._camera = CameraInput(self._pipeline, topics.CAMERA_INFO)
        compressed = settings.image_transport == "compressed"  # image_transport's choice, and
        image_topic = (self.resolve_topic_name(topics.IMAGE) + "/compressed"  # its topic name
                       if compressed else topics.IMAGE)
        self._input = FrameInput(self._pipeline, self._camera, image_topic, os.environ)
        self._pending: ImageFields | None = None  # came before the first CameraInfo
        self._health = DetectorHealth()  # O(1) per frame, read by the 1 Hz diagnostics timer
        self._diagnostics = NodeDiagnostics(self, self._status)
        self._pub = self.create_publisher(PointStamped, topics.LINE_FEATURES, 10)  # depth 10
        self._curve_pub = self.create_publisher(TwistWithCovarianceStamped,
                                                topics.CURVE_FEATURES, 10)
        self._end_pub = self.create_publisher(Range, topics.TAPE_END, 10)
        self._path_pub = self.create_publisher(Path, topics.TAPE_PATH, 10)
        self._debug_pub = None
        self._on_change(self._params.config, frozenset({"publish_debug_image"}))
        reliable = settings.image_qos_reliability == "reliable"
        policy = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        image_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=settings.image_qos_depth,
                               reliability=policy)
        events = SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible_qos)
        # Same reliability as the image: a camera driver publishes both with one QoS.
        subscribe_camera(self, image_topic, compressed, self._on_image, self._on_info,
                         (image_qos, QoSProfile(depth=5, reliability=policy)), self._warn,
                         event_callbacks=events)
        if self._pipeline.uses_odometry:  # a forward camera's tape memory (odometry_memory)
            self.create_subscription(Odometry, topics.ODOM, lambda m: self._pipeline.on_odometry(
                *odometry_twist(m)), 10)
        self.get_logger().info(f"line_detector: {self.resolve_topic_name(image_topic)} ("
                               f"{settings.image_qos_reliability}, depth {image_qos.depth}) -> "
                               f"{self.resolve_topic_name(topics.LINE_FEATURES)}")

    @property
    def intrinsics(self) -> CameraIntrinsics | None:
        """Return the camera of the latest CameraInfo; None before the first or while unusable."""
        return self._camera.intrinsics

    def _on_change(self, config: NodeSettings, changed: frozenset[str]) -> None:
        self._pipeline.reconfigure(config, changed)
        wanted = self._pipeline.settings.publish_debug_image
        if "publish_debug_image" in changed and wanted != (self._debug_pub is not None):
            if self._debug_pub is not None:
                self.destroy_publisher(self._debug_pub)
            self._debug_pub = self.create_publisher(Image, DEBUG_IMAGE, 2) if wanted else None

    def _on_incompatible_qos(self, _info: Any) -> None:
        self._warn("qos", hints.incompatible_qos_advice(
            f"{topics.IMAGE} / {topics.CAMERA_INFO}", self._params["image_qos_reliability"]))

    def _on_info(self, key: tuple) -> None:  # cdr_fields.camera_info's fields
        kind, message, error = self._camera.update(key)
        if error:
            self.get_logger().error(message)
        else:
            self._warn(kind, message)
        if self._pending is not None and self._camera.intrinsics is not None:
            pending, self._pending = self._pending, None
            self._on_image(pending)

    def _on_image(self, msg: ImageFields) -> None:
        if not self._camera.received:
            # Start-up race: the first CameraInfo (same stamp) may arrive just after its image.
            # Hold one frame; a second image means the CameraInfo is really missing.
            previous, self._pending = self._pending, msg
            if previous is None:
                return
            msg = previous
        header = image_header(msg)
        stamp = stamp_seconds(header.stamp)
        if not self._in_order(stamp):
            return
        started = time.perf_counter()
        frame = self._input.measure(msg.data, msg.width, msg.height, msg.step, msg.encoding,
                                    msg.is_bigendian, stamp)
        for kind, text in frame.warnings:
            self._warn(kind, text)
        debug = self._debug_pub is not None and self._debug_pub.get_subscription_count() > 0
        canvas = self._input.debug_canvas(frame) if debug else None  # drawn for subscribers
        if canvas is not None:  # serialized here: no Python Image, no conversion (cdr_messages)
            self._debug_pub.publish(image_cdr(header, canvas, "bgr8"))
        line = frame.line
        self._health.frame(self.get_clock().now().nanoseconds * 1e-9,
                           time.perf_counter() - started, line.found, line.confidence,
                           line.reason)
        self._publish(header, frame)
        if line.found:  # after the features: nothing delays them
            self._warn("camera_height", hints.camera_height_advice(
                self._pipeline.detector.config, self._pipeline.camera_height_hint()),
                hints.HINT_PERIOD)

    def _publish(self, header: Any, frame: Any) -> None:
        self._end_pub.publish(tape_end_cdr(header, *self._pipeline.tape_end()))  # as bytes
        self._path_pub.publish(tape_path_cdr(header.stamp, self._pipeline.tape_path()))
        if self._pipeline.curvature.enabled:  # before line_features: the lockstep waits for it
            curve, warning = self._input.curve(frame)
            self._warn("curve", warning)
            self._curve_pub.publish(curve_features_msg(header, curve))
        line = Features.of_line(frame.line)
        self._pub.publish(line_features_cdr(header, line.rho, line.theta, line.confidence))

    def _status(self, now: float) -> list[Status]:
        statuses = [self._health.status(status_name(self, "line detection"), now,
                                        self._camera.problem, hardware_id(self))]
        # does the tape fit the camera's floor view
        view = StatusBuilder(status_name(self, "floor view"), hardware_id(self))
        problem = self._pipeline.view_problem()
        statuses.append((view.warn(problem) if problem else view).build("the tape fits"))
        return statuses

    def _in_order(self, stamp: float) -> bool:
        """Return False for a frame older than the last one used (dropped: tracking kept)."""
        last = self._order.last_stamp
        order = self._order.check(stamp, self.get_clock().now().nanoseconds * 1e-9)
        if order is Order.DROP:
            self._warn("order", hints.dropped_frame(topics.IMAGE, stamp, last))
            return False
        if order is Order.RESTART:
            self.get_logger().info(hints.stamps_restarted(topics.IMAGE, last, stamp))
            self._pipeline.reset()
        return True


def main(args: list[str] | None = None) -> int:
    """Run the line detector until Ctrl-C or SIGTERM."""
    return run_node(LineDetectorNode, "line_detector", args)


if __name__ == "__main__":
    raise SystemExit(main())
