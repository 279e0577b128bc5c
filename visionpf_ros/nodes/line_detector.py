"""line_detector: sensor_msgs/Image + CameraInfo in, the line's image-plane features out.

Subscribes ``/camera/image_raw`` and ``/camera/camera_info``; publishes one
``/line_features`` (geometry_msgs/PointStamped) per image with the image's header:
x = rho, y = theta [rad], z = confidence; no line (or an unusable frame): NaN, NaN, 0.
Optional ``/line_detector/debug_image`` (bgr8). Detection lives in
``visionpf_ros.core.line_detection``; see docs/line_detector.md.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import fields
from typing import Any

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from visionpf_ros.core.camera import CameraIntrinsics
from visionpf_ros.core.line_detection import (CHANNELS, POLARITIES, DetectorConfig,
                                              ImageFormatError, LineDetector, LineMeasurement,
                                              draw_detection, image_to_gray)
from visionpf_ros.nodes.runner import run_node

IMAGE_TOPIC = "/camera/image_raw"
INFO_TOPIC = "/camera/camera_info"
FEATURES_TOPIC = "/line_features"
DEBUG_TOPIC = "/line_detector/debug_image"
WARN_PERIOD = 2.0  # [s] per warning kind
_DEFAULTS = DetectorConfig()
_SUPPORTED_DISTORTION = ("", "plumb_bob", "rational_polynomial")


def _float_range(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]


def _int_range(lo: int, hi: int) -> list[IntegerRange]:
    return [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]


# name -> (default, description, range or None); detector fields map 1:1 onto DetectorConfig.
_DETECTOR_PARAMS: dict[str, tuple[Any, str, tuple | None]] = {
    "polarity": (_DEFAULTS.polarity, "tape polarity: 'dark' (dark tape on a light floor) or 'light'", None),
    "tape_width_px": (_DEFAULTS.tape_width_px, "expected tape width [px] (0.05 m at 1 m with f = 160 px: 8)", (1.0, 200.0)),
    "downsample": (_DEFAULTS.downsample, "pyramid levels processed below full resolution (1 = half)", (0, 3)),
    "smoothing_sigma": (_DEFAULTS.smoothing_sigma, "Gaussian smoothing sigma [px at the processing resolution]; 0 = off", (0.0, 10.0)),
    "background_kernel_factor": (_DEFAULTS.background_kernel_factor, "background flattening square = this x tape width", (1.5, 20.0)),
    "normalize_illumination": (_DEFAULTS.normalize_illumination, "divide the tape contrast by the local floor level (uneven lighting)", None),
    "line_filter": (_DEFAULTS.line_filter, "oriented line filters before thresholding: finds the tape on heavily textured "
                    "floors (texture blotches as dark as the tape), ~1.2 ms more per frame", None),
    "threshold": (_DEFAULTS.threshold, "fixed threshold on the flattened contrast [0..255]; 0 = automatic (Otsu with a noise floor)", (0.0, 255.0)),
    "noise_factor": (_DEFAULTS.noise_factor, "automatic threshold >= background median + this x noise sigma", (0.0, 20.0)),
    "min_contrast": (_DEFAULTS.min_contrast, "automatic threshold never below this [grey levels]", (0.0, 255.0)),
    "min_length_px": (_DEFAULTS.min_length_px, "shortest tape support accepted as a line [px]", (2.0, 10000.0)),
    "min_confidence": (_DEFAULTS.min_confidence, "confidence below this -> no line", (0.0, 1.0)),
    "forward_direction": (_DEFAULTS.forward_direction, "[rad] first-frame direction of travel is within +-90 deg of this (0 = camera forward = image up)", (-math.pi, math.pi)),
    "continuity_timeout": (_DEFAULTS.continuity_timeout, "[s] without a line for longer than this, the direction is re-initialised from forward_direction", (0.0, 3600.0)),
    "max_jump_theta": (_DEFAULTS.max_jump_theta, "[rad] a candidate this close (and max_jump_rho) to the previous line is preferred over a longer one", (0.01, math.pi)),
    "max_jump_rho": (_DEFAULTS.max_jump_rho, "[image-plane units] see max_jump_theta", (0.001, 10.0)),
    "unwrap_theta": (_DEFAULTS.unwrap_theta, "publish theta continuous (unwrapped) instead of wrapped to [-pi, pi)", None),
    "roi_x": (0, "region of interest: left column [px]", (0, 100000)),
    "roi_y": (0, "region of interest: top row [px]", (0, 100000)),
    "roi_width": (0, "region of interest width [px]; 0 = to the right edge", (0, 100000)),
    "roi_height": (0, "region of interest height [px]; 0 = to the bottom edge", (0, 100000)),
}
_ROI = ("roi_x", "roi_y", "roi_width", "roi_height")


class LineDetectorNode(Node):
    """Thin shell around :class:`visionpf_ros.core.line_detection.LineDetector`."""

    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("node_name", "line_detector")
        super().__init__(**node_kwargs)
        self._last_warn: dict[str, float] = {}
        for name, (default, description, rng) in _DETECTOR_PARAMS.items():
            self._declare(name, default, description, rng)
        self._declare("color_channel", "gray", "colour images: 'gray' (luma) or the 'red', 'green' or 'blue' "
                      "channel, for a coloured tape whose luma is close to the floor's", None)
        self._declare("publish_debug_image", False, f"publish {DEBUG_TOPIC} (bgr8, line drawn on the frame)", None)
        self._declare("image_qos_reliability", "reliable",
                      "image subscription reliability: 'reliable' or 'best_effort' (read-only; best_effort also "
                      "matches best-effort cameras but drops large frames without a big shared-memory segment)",
                      None, read_only=True)
        self._declare("image_qos_depth", 5, "image subscription queue depth (read-only)", (1, 100), read_only=True)

        if self.get_parameter("color_channel").value not in CHANNELS:
            raise ValueError(f"color_channel must be one of {CHANNELS}, got {self.get_parameter('color_channel').value!r}")
        self._channel: str = self.get_parameter("color_channel").value
        reliability = self.get_parameter("image_qos_reliability").value
        if reliability not in ("reliable", "best_effort"):
            raise ValueError(f"image_qos_reliability must be 'reliable' or 'best_effort', got {reliability!r}")
        self._detector = LineDetector(self._config_from({}))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._intrinsics: CameraIntrinsics | None = None
        self._info_key: tuple | None = None
        self._info_problem = f"no CameraInfo received on {INFO_TOPIC}"
        self._pending: Image | None = None  # an image that came before the first CameraInfo
        self._reliability = reliability
        self._transport_hint_given = False
        self._frames = 0
        self._found = 0
        self._busy_s = 0.0

        self._pub = self.create_publisher(PointStamped, FEATURES_TOPIC, QoSProfile(depth=10))
        self._debug_pub = None
        if self.get_parameter("publish_debug_image").value:
            self._debug_pub = self.create_publisher(Image, DEBUG_TOPIC, QoSProfile(depth=2))
        policy = ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
        image_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST,
                               depth=int(self.get_parameter("image_qos_depth").value), reliability=policy)
        self.create_subscription(Image, IMAGE_TOPIC, self._on_image, image_qos,
                                 event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible_qos))
        # Same reliability as the image: a camera driver publishes both with one QoS.
        self.create_subscription(CameraInfo, INFO_TOPIC, self._on_info, QoSProfile(depth=5, reliability=policy),
                                 event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible_qos))
        self.get_logger().info(f"line_detector: {IMAGE_TOPIC} ({reliability}, depth {image_qos.depth}) + "
                               f"{INFO_TOPIC} -> {FEATURES_TOPIC}")

    # ------------------------------------------------------------------ parameters
    def _declare(self, name: str, default: Any, description: str, rng: tuple | None, read_only: bool = False) -> None:
        descriptor = ParameterDescriptor(description=description, read_only=read_only)
        if rng is not None:
            if isinstance(default, bool) or not isinstance(default, (int, float)):
                raise TypeError(name)
            if isinstance(default, int):
                descriptor.type = ParameterType.PARAMETER_INTEGER
                descriptor.integer_range = _int_range(*rng)
            else:
                descriptor.type = ParameterType.PARAMETER_DOUBLE
                descriptor.floating_point_range = _float_range(*rng)
        self.declare_parameter(name, default, descriptor)

    def _config_from(self, changes: dict[str, Any]) -> DetectorConfig:
        """DetectorConfig from the current parameters with ``changes`` applied (ValueError if invalid)."""
        values = {name: changes.get(name, self.get_parameter(name).value) for name in _DETECTOR_PARAMS}
        kwargs = {f.name: values[f.name] for f in fields(DetectorConfig) if f.name in values}
        for name in ("tape_width_px", "smoothing_sigma", "background_kernel_factor", "threshold", "noise_factor",
                     "min_contrast", "min_length_px", "min_confidence", "forward_direction", "continuity_timeout",
                     "max_jump_theta", "max_jump_rho"):
            kwargs[name] = float(kwargs[name])
        kwargs["roi"] = tuple(int(values[n]) for n in _ROI)
        return DetectorConfig(**kwargs)

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        if "polarity" in changes and changes["polarity"] not in POLARITIES:
            return SetParametersResult(successful=False, reason=f"polarity must be one of {POLARITIES}")
        if "color_channel" in changes and changes["color_channel"] not in CHANNELS:
            return SetParametersResult(successful=False, reason=f"color_channel must be one of {CHANNELS}")
        try:
            config = self._config_from({k: v for k, v in changes.items() if k in _DETECTOR_PARAMS})
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._detector.config = config
        self._channel = changes.get("color_channel", self._channel)
        if "publish_debug_image" in changes:
            if changes["publish_debug_image"] and self._debug_pub is None:
                self._debug_pub = self.create_publisher(Image, DEBUG_TOPIC, QoSProfile(depth=2))
            elif not changes["publish_debug_image"] and self._debug_pub is not None:
                self.destroy_publisher(self._debug_pub)
                self._debug_pub = None
        if "forward_direction" in changes:
            self._detector.reset()  # a new reference direction applies from the next frame
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ callbacks
    def _warn(self, kind: str, message: str) -> None:
        """Warning rate-limited per kind (rclpy's throttle is per call site)."""
        now = time.monotonic()
        if now - self._last_warn.get(kind, -math.inf) >= WARN_PERIOD:
            self._last_warn[kind] = now
            self.get_logger().warning(message)

    def _on_incompatible_qos(self, info: Any) -> None:
        self._warn("qos", f"{IMAGE_TOPIC} / {INFO_TOPIC}: the publisher's QoS is incompatible with this subscription "
                          f"(image_qos_reliability={self.get_parameter('image_qos_reliability').value}); "
                          "a best-effort camera needs image_qos_reliability:=best_effort")

    def _on_info(self, msg: CameraInfo) -> None:
        key = (msg.width, msg.height, tuple(msg.k), tuple(msg.d), msg.distortion_model,
               msg.binning_x, msg.binning_y, msg.roi.width, msg.roi.height)
        if key == self._info_key:
            return
        self._info_key = key
        problem = None
        if msg.distortion_model not in _SUPPORTED_DISTORTION and any(v != 0.0 for v in msg.d):
            problem = f"unsupported distortion model '{msg.distortion_model}' (plumb_bob supported)"
        elif msg.binning_x > 1 or msg.binning_y > 1 or msg.roi.width or msg.roi.height:
            problem = "CameraInfo binning/roi is not supported (publish the full-resolution calibration)"
        else:
            try:
                intrinsics = CameraIntrinsics.from_camera_info(msg.width, msg.height, msg.k, msg.d)
            except ValueError as exc:
                problem = f"invalid CameraInfo: {exc}"
        if problem is not None:
            self._intrinsics, self._info_problem = None, problem
            self._warn("info", f"{INFO_TOPIC}: {problem}")
            return
        self._intrinsics = intrinsics
        self._info_problem = ""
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
        t0 = time.perf_counter()
        self._frames += 1
        result = self._measure(msg)
        out = PointStamped()
        out.header = msg.header
        out.point.x, out.point.y, out.point.z = (result.rho, result.theta, result.confidence) if result.found \
            else (math.nan, math.nan, 0.0)
        self._pub.publish(out)
        self._busy_s += time.perf_counter() - t0
        if result.found:
            self._found += 1

    def _measure(self, msg: Image) -> LineMeasurement:
        """The frame's measurement; any problem -> a warning and 'no line' (never stale numbers)."""
        intr = self._intrinsics
        if intr is None:
            self._warn("info", f"dropping frame: {self._info_problem}")
            return LineMeasurement.none(self._info_problem)
        try:
            gray = image_to_gray(msg.data, msg.width, msg.height, msg.step, msg.encoding, bool(msg.is_bigendian),
                                 self._channel)
        except ImageFormatError as exc:
            self._warn(f"image:{exc.kind}", f"{IMAGE_TOPIC}: unusable image: {exc}")
            return LineMeasurement.none(str(exc))
        self._transport_hint(len(msg.data))
        if (msg.width, msg.height) != (intr.width, intr.height):
            reason = f"image {msg.width}x{msg.height} does not match CameraInfo {intr.width}x{intr.height}"
            self._warn("size", f"{IMAGE_TOPIC}: {reason}")
            return LineMeasurement.none(reason)
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        try:
            result = self._detector.process(gray, intr, stamp)
        except Exception as exc:  # a detector bug must not take the node down
            self._warn("detect", f"detection failed: {type(exc).__name__}: {exc}")
            return LineMeasurement.none(f"detection failed: {exc}")
        if self._debug_pub is not None:
            self._publish_debug(msg, gray, result)
        return result

    def _transport_hint(self, frame_bytes: int) -> None:
        """Once: frames above Fast DDS's default 512 kB shared-memory segment, received best-effort
        without a larger segment, are mostly lost across processes (docs/line_detector.md)."""
        if self._transport_hint_given or frame_bytes <= 512 * 1024 or self._reliability != "best_effort":
            return
        self._transport_hint_given = True
        if not os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
            self.get_logger().warning(
                f"{frame_bytes / 1e3:.0f} kB frames received best-effort without a Fast DDS profile: across "
                "processes most are lost; use image_qos_reliability:=reliable or "
                "FASTRTPS_DEFAULT_PROFILES_FILE=<share>/visionpf_ros/config/fastdds_shm.xml")

    def _publish_debug(self, msg: Image, gray, result: LineMeasurement) -> None:
        x0, y0, x1, y1 = self._detector.config.roi_in(msg.width, msg.height)
        canvas = draw_detection(gray, result, (x0, y0, x1, y1))
        img = Image()
        img.header = msg.header
        img.height, img.width = canvas.shape[:2]
        img.encoding = "bgr8"
        img.step = img.width * 3
        img.data = canvas.tobytes()
        self._debug_pub.publish(img)

    @property
    def statistics(self) -> dict[str, float]:
        """Frames received, frames with a line, mean callback time [s]."""
        return {"frames": self._frames, "found": self._found,
                "mean_callback_s": self._busy_s / self._frames if self._frames else 0.0}


def main(args: list[str] | None = None) -> int:
    return run_node(LineDetectorNode, "line_detector", args)


if __name__ == "__main__":
    raise SystemExit(main())
