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
line_detector: sensor_msgs/Image + CameraInfo in, the line's image-plane features out.

Subscribes ``camera/image_raw`` and ``camera/camera_info``; publishes one ``line_features``
(geometry_msgs/PointStamped) per image with the image's header: x = rho, y = theta [rad],
z = confidence; no line (or an unusable frame): NaN, NaN, 0. A frame stamped before the last
one used is dropped without an output, keeping the tracking state
(``visionpf_ros.core.vision.frame_order``). Optional
``line_detector/debug_image`` (bgr8). The processing (line, ground projection, curve) is
``visionpf_ros.core.vision.feature_pipeline``, the same objects the sweep's core fidelity calls;
detection lives in ``visionpf_ros.core.vision.line_detection``; see docs/line_detector.md.

With ``curvature_enabled`` it also publishes ``curve_features``
(geometry_msgs/TwistWithCovarianceStamped, the image's header) from
``visionpf_ros.core.vision.curvature``: twist.linear = (rho, theta, kappa) of the tape's tangent at
its point nearest the optical axis, angular.x = confidence, angular.y = 1 at the path's end; the
covariance's top-left 3 x 3 block is that of (rho, theta, kappa). No line: NaN and confidence 0.
docs/curved_paths.md has the mapping.
"""
from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, TwistWithCovarianceStamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from visionpf_ros import topics
from visionpf_ros.core.geometry.camera import CameraIntrinsics, validate_camera_info
from visionpf_ros.core.vision.curvature import CurveMeasurement
from visionpf_ros.core.vision.feature_pipeline import (NODE_PARAMETERS, FeaturePipeline,
                                                       PipelineConfig, grey_of)
from visionpf_ros.core.vision.frame_order import FrameOrder, Order
from visionpf_ros.core.monitoring.health import Accumulator, RateTracker, Status, detector_status
from visionpf_ros.core.vision.line_detection import (ImageFormatError, LineMeasurement,
                                                     draw_detection)
from visionpf_ros.nodes.diagnostics import NodeDiagnostics, hardware_id, status_name
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.nodes.runner import run_node

__all__ = ["NODE_PARAMETERS", "LineDetectorNode", "main"]

WARN_PERIOD = 2.0  # [s] per warning kind
HINT_PERIOD = 30.0  # [s] between camera_height hints: a setting to change, not a fault
# Fast DDS's default shared-memory segment: larger best-effort frames are mostly lost
# across processes without config/fastdds_shm.xml.
SHM_SEGMENT_BYTES = 512 * 1024


class LineDetectorNode(Node):
    """Thin shell around :class:`visionpf_ros.core.vision.feature_pipeline.FeaturePipeline`."""

    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("node_name", "line_detector")
        super().__init__(**node_kwargs)
        self._last_warn: dict[str, float] = {}
        self._params = NodeParameters(self, NODE_PARAMETERS, self._on_change)
        self._pipeline = FeaturePipeline(self._params.config)
        settings = self._pipeline.settings
        self._mount_problem = ""
        self._order = FrameOrder()
        self._intrinsics: CameraIntrinsics | None = None
        self._info_key: tuple | None = None
        self._info_problem = f"no CameraInfo received on {topics.CAMERA_INFO}"
        self._pending: Image | None = None  # an image that came before the first CameraInfo
        self._transport_hint_given = False
        # health: O(1) counters per frame, read by the 1 Hz diagnostics timer
        self._frames = RateTracker()
        self._processing = Accumulator()
        self._confidence = Accumulator()
        self._found_in_window = 0
        self._last_found: bool | None = None
        self._no_line_reason = ""
        self._diagnostics = NodeDiagnostics(self, self._health)

        self._pub = self.create_publisher(PointStamped, topics.LINE_FEATURES, QoSProfile(depth=10))
        self._curve_pub = self.create_publisher(TwistWithCovarianceStamped,
                                                topics.CURVE_FEATURES, QoSProfile(depth=10))
        self._debug_pub = None
        self._on_change(self._params.config, frozenset({"publish_debug_image"}))
        reliable = settings.image_qos_reliability == "reliable"
        policy = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        image_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=settings.image_qos_depth,
                               reliability=policy)
        self.create_subscription(Image, topics.IMAGE, self._on_image, image_qos,
                                 event_callbacks=self._qos_events())
        # Same reliability as the image: a camera driver publishes both with one QoS.
        self.create_subscription(CameraInfo, topics.CAMERA_INFO, self._on_info,
                                 QoSProfile(depth=5, reliability=policy),
                                 event_callbacks=self._qos_events())
        self.get_logger().info(
            f"line_detector: {self.resolve_topic_name(topics.IMAGE)} "
            f"({settings.image_qos_reliability}, depth {image_qos.depth}) + "
            f"{self.resolve_topic_name(topics.CAMERA_INFO)} -> "
            f"{self.resolve_topic_name(topics.LINE_FEATURES)}")

    @property
    def intrinsics(self) -> CameraIntrinsics | None:
        """Return the camera of the latest CameraInfo; None before the first or while unusable."""
        return self._intrinsics

    def _on_change(self, config: PipelineConfig, changed: frozenset[str]) -> None:
        self._pipeline.reconfigure(config, changed)
        settings = self._pipeline.settings
        if "publish_debug_image" in changed:
            if settings.publish_debug_image and self._debug_pub is None:
                self._debug_pub = self.create_publisher(Image, topics.DETECTOR_DEBUG_IMAGE,
                                                        QoSProfile(depth=2))
            elif not settings.publish_debug_image and self._debug_pub is not None:
                self.destroy_publisher(self._debug_pub)
                self._debug_pub = None

    def _warn(self, kind: str, message: str, period: float = WARN_PERIOD) -> None:
        """Warning rate-limited per kind (rclpy's throttle is per call site)."""
        now = time.monotonic()
        if now - self._last_warn.get(kind, -math.inf) >= period:
            self._last_warn[kind] = now
            self.get_logger().warning(message)

    def _qos_events(self) -> SubscriptionEventCallbacks:
        return SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible_qos)

    def _on_incompatible_qos(self, info: Any) -> None:
        self._warn("qos", f"{topics.IMAGE} / {topics.CAMERA_INFO}: the publisher's QoS is "
                          "incompatible with this subscription (image_qos_reliability="
                          f"{self._params['image_qos_reliability']}); a best-effort camera "
                          "needs image_qos_reliability:=best_effort")

    def _on_info(self, msg: CameraInfo) -> None:
        key = (msg.width, msg.height, tuple(msg.k), tuple(msg.d), msg.distortion_model,
               msg.binning_x, msg.binning_y, msg.roi.width, msg.roi.height)
        if key == self._info_key:
            return
        self._info_key = key
        try:
            self._intrinsics = validate_camera_info(*key)
        except ValueError as exc:
            self._intrinsics, self._info_problem = None, f"invalid CameraInfo: {exc}"
            self._warn("info", f"{topics.CAMERA_INFO}: {self._info_problem}")
            return
        self._info_problem = ""
        try:  # per-camera work (tables, the bird's-eye map), off the image path
            problem = self._pipeline.prepare(self._intrinsics)
        except Exception as exc:  # a detector bug must not take the node down
            self._warn("detect", f"preparing the camera failed: {type(exc).__name__}: {exc}")
        else:
            if problem and problem != self._mount_problem:  # once per distinct problem
                self.get_logger().error(f"{topics.CAMERA_INFO} {msg.width}x{msg.height}: the "
                                        f"believed camera mount does not fit: {problem}; "
                                        "publishing no line")
            self._mount_problem = problem
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self._on_image(pending)

    def _on_image(self, msg: Image) -> None:
        if self._info_key is None:
            # Start-up race: the first CameraInfo (same stamp) may arrive just after its image.
            # Hold one frame; a second image means the CameraInfo is really missing.
            previous, self._pending = self._pending, msg
            if previous is None:
                return
            msg = previous
        if not self._in_order(msg):
            return
        started = time.perf_counter()
        result, gray = self._measure(msg)
        self._count(result, time.perf_counter() - started)
        # before line_features: the lockstep simulator waits for that
        if self._pipeline.curvature.enabled:
            self._publish_curve(msg, gray)
        out = PointStamped()
        out.header = msg.header
        out.point.x, out.point.y, out.point.z = ((result.rho, result.theta, result.confidence)
                                                 if result.found else (math.nan, math.nan, 0.0))
        self._pub.publish(out)
        if result.found:
            self._height_hint()     # after the features: nothing delays them

    def _count(self, result: LineMeasurement, seconds: float) -> None:
        self._frames.tick(self.get_clock().now().nanoseconds * 1e-9)
        self._processing.add(seconds)
        self._confidence.add(result.confidence)
        self._last_found = result.found
        if result.found:
            self._found_in_window += 1
        else:
            self._no_line_reason = result.reason

    def _height_hint(self) -> None:
        """Tell the user the camera height the tracked tape implies, if not the one set."""
        hint = self._pipeline.camera_height_hint()
        if hint is None:
            return
        cfg = self._pipeline.detector.config
        self._warn("camera_height",
                   f"the tape is tracked {cfg.camera_height / hint:.2f}x as wide as tape_width_m "
                   f"{cfg.tape_width_m} m gives at camera_height {cfg.camera_height} m: the "
                   f"camera looks about {hint:.2f} m above the floor. Set camera_height (or the "
                   f"camera mount) to it: with a wrong height every new line takes a second "
                   f"look, and a seam of the expected width can pass for tape", HINT_PERIOD)

    def _health(self, now: float) -> list[Status]:
        found, self._found_in_window = self._found_in_window, 0
        return [detector_status(status_name(self, "line detection"), self._frames.window(now),
                                self._processing.window(), self._confidence.window(), found,
                                self._last_found, self._no_line_reason, self._info_problem,
                                hardware_id(self))]

    def _publish_curve(self, msg: Image, gray: Any) -> None:
        curve = CurveMeasurement.none("no usable image")
        if gray is not None:
            try:
                curve = self._pipeline.curve_of(gray, self._intrinsics)
            except Exception as exc:  # an estimator bug must not take the node down
                self._warn("curve", f"curvature failed: {type(exc).__name__}: {exc}")
        out = TwistWithCovarianceStamped()
        out.header = msg.header
        lin, ang = out.twist.twist.linear, out.twist.twist.angular
        cov = np.zeros((6, 6))
        if curve.valid:
            lin.x, lin.y, lin.z = curve.rho, curve.theta, curve.kappa
            ang.x = curve.confidence
            cov[:3, :3] = curve.covariance
        else:
            lin.x = lin.y = lin.z = math.nan
            cov[:3, :3] = np.nan
        ang.y = 1.0 if curve.path_end else 0.0
        out.twist.covariance = [float(c) for c in cov.ravel()]
        self._curve_pub.publish(out)

    def _in_order(self, msg: Image) -> bool:
        """Return False for a frame older than the last one used (dropped: tracking kept)."""
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        last = self._order.last_stamp
        order = self._order.check(stamp, self.get_clock().now().nanoseconds * 1e-9)
        if order is Order.DROP:
            self._warn("order", f"{topics.IMAGE}: frame stamped {stamp:.3f} s, before the last "
                                f"one used ({last:.3f} s): dropped, tracking kept")
            return False
        if order is Order.RESTART:
            self.get_logger().info(f"{topics.IMAGE}: stamps restarted ({last:.3f} -> "
                                   f"{stamp:.3f} s): tracking reset")
            self._pipeline.reset()
        return True

    def _measure(self, msg: Image) -> tuple[LineMeasurement, Any]:
        """
        Measure the frame: its measurement and its grey image (None if unusable).

        Any problem: a warning and 'no line', never stale numbers.
        """
        intr = self._intrinsics
        if intr is None:
            self._warn("info", f"dropping frame: {self._info_problem}")
            return LineMeasurement.none(self._info_problem), None
        try:
            image, order = self._pipeline.decode(msg.data, msg.width, msg.height, msg.step,
                                                 msg.encoding, bool(msg.is_bigendian))
        except ImageFormatError as exc:
            self._warn(f"image:{exc.kind}", f"{topics.IMAGE}: unusable image: {exc}")
            return LineMeasurement.none(str(exc)), None
        self._transport_hint(len(msg.data))
        if (msg.width, msg.height) != (intr.width, intr.height):
            reason = (f"image {msg.width}x{msg.height} does not match CameraInfo "
                      f"{intr.width}x{intr.height}")
            self._warn("size", f"{topics.IMAGE}: {reason}")
            return LineMeasurement.none(reason), None
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        try:
            result = self._pipeline.line(image, intr, stamp, order or "rgb")
        except Exception as exc:  # a detector bug must not take the node down
            self._warn("detect", f"detection failed: {type(exc).__name__}: {exc}")
            return LineMeasurement.none(f"detection failed: {exc}"), grey_of(image, order)
        if self._debug_pub is not None:
            self._publish_debug(msg, image, order, result)
        return result, grey_of(image, order)

    def _transport_hint(self, frame_bytes: int) -> None:
        """
        Warn once that large best-effort frames without a Fast DDS profile get lost.

        Across processes most of them are (docs/line_detector.md).
        """
        if (self._transport_hint_given or frame_bytes <= SHM_SEGMENT_BYTES
                or self._pipeline.settings.image_qos_reliability != "best_effort"):
            return
        self._transport_hint_given = True
        if not os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
            self.get_logger().warning(
                f"{frame_bytes / 1e3:.0f} kB frames received best-effort without a Fast DDS "
                "profile: across processes most are lost; use image_qos_reliability:=reliable or "
                "FASTRTPS_DEFAULT_PROFILES_FILE=<share>/visionpf_ros/config/fastdds_shm.xml")

    def _publish_debug(self, msg: Image, image: Any, order: str, result: LineMeasurement) -> None:
        roi = self._pipeline.detector.config.roi_in(msg.width, msg.height)
        canvas = draw_detection(image, result, roi, order or "bgr")
        img = Image(header=msg.header, height=canvas.shape[0], width=canvas.shape[1],
                    encoding="bgr8", step=canvas.shape[1] * 3)
        img.data = canvas.tobytes()
        self._debug_pub.publish(img)


def main(args: list[str] | None = None) -> int:
    """Run the line detector until Ctrl-C or SIGTERM."""
    return run_node(LineDetectorNode, "line_detector", args)


if __name__ == "__main__":
    raise SystemExit(main())
