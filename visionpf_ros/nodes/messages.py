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
The package's own message layouts, converted in one place (README, "Topics and message types").

- ``line_features`` (geometry_msgs/PointStamped): point.x = rho, .y = theta [rad],
  .z = confidence; no line: NaN, NaN, 0.
- ``curve_features`` (geometry_msgs/TwistWithCovarianceStamped): twist.linear = (rho, theta,
  kappa), angular.x = confidence, angular.y = 1 at the path's end; the covariance's top-left
  3 x 3 block is that of (rho, theta, kappa); no line: NaN and confidence 0.
- ``tape_end`` (sensor_msgs/Range): range = arc length to the tape's visible end, +inf when
  the tape runs on out of view; max_range = the visible length ahead.
- ``tape_path`` (nav_msgs/Path, frame ``base_link``): the tape in view from the reference
  point to its far end, orientation = the tangent's yaw; no poses without a line.
- ``wheel_torques`` (std_msgs/Float64MultiArray [tau_left, tau_right]), ``cmd_vel``
  (geometry_msgs/TwistStamped) and ``controller/state`` (sensor_msgs/JointState: labelled
  scalars in ``position``).
- the visualizer's markers: one ``visualization_msgs/Marker`` per scene shape.
- camera images as ``sensor_msgs/CompressedImage`` (image_transport's ``compressed``: format
  ``"<encoding>; png|jpeg compressed mono8|bgr8"``, ``visionpf_ros.core.vision.image_codec``).

What "no line" is, is :class:`visionpf_ros.core.vision.features.Features`'s to say.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Iterable, NamedTuple, Optional, Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import (Point, PointStamped, Pose, PoseStamped, Quaternion, TwistStamped,
                               TwistWithCovarianceStamped)
from nav_msgs.msg import Path
import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, JointState, Range
from std_msgs.msg import Float64MultiArray, Header
from visualization_msgs.msg import Marker

from visionpf_ros import topics
from visionpf_ros.recording import cdr_fields
from visionpf_ros.core.vision import image_codec
from visionpf_ros.core.vision.features import Features
from visionpf_ros.core.viz.scene import ARROW, Shape

NS_PER_S = 1_000_000_000


def stamp_seconds(stamp: Time) -> float:
    """Return a header stamp in seconds: sec + 1e-9 nanosec (the nodes' one conversion)."""
    return stamp.sec + 1e-9 * stamp.nanosec


def odometry_twist(msg: Any) -> tuple[float, float, float]:
    """Return nav_msgs/Odometry's (stamp [s], forward speed [m/s], yaw rate [rad/s])."""
    twist = msg.twist.twist
    return stamp_seconds(msg.header.stamp), twist.linear.x, twist.angular.z


def stamp_ns(stamp: Time) -> int:
    """Return a header stamp in integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def seconds_of_ns(t_ns: int) -> float:
    """Return :func:`stamp_seconds` of the stamp ``t_ns`` (the same float, bit for bit)."""
    sec, nanosec = divmod(t_ns, NS_PER_S)
    return sec + 1e-9 * nanosec


def subscribe_fields(node: Any, msg_type: type, topic: str, callback: Callable[[tuple], None],
                     qos: Any = 10, on_error: Optional[Callable[[str], None]] = None,
                     **kwargs: Any) -> Any:
    """
    Subscribe ``topic`` raw; ``callback`` gets the tuple ``recording.cdr_fields`` reads.

    The fields come straight from the CDR bytes (rclpy's decoder for what the fast reader does
    not read): the values of the decoded message, without rclpy building each of its fields
    in Python first (25-70 us per message for an Odometry, bench/bench_rclpy_costs.py).
    ``on_error``: gets one line for a message neither reads (torn), which is dropped; without
    it the decoder's error is raised. ``kwargs``: ``create_subscription``'s.
    """
    type_name = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"

    def decode(data: bytes) -> Any:
        return deserialize_message(data, msg_type)

    def on_data(data: bytes) -> None:
        try:
            read = cdr_fields.fields(type_name, data, decode)
        except Exception as exc:  # rclpy's decoder: a torn or malformed message
            if on_error is None:
                raise
            reason = (str(exc).strip().splitlines() or [""])[0]  # rmw's text: several lines
            on_error(f"{subscription.topic_name}: unreadable {msg_type.__name__} ({len(data)} "
                     f"bytes) dropped: {type(exc).__name__}: {reason}")
            return
        callback(read)

    subscription = node.create_subscription(msg_type, topic, on_data, qos, raw=True, **kwargs)
    return subscription


ImageFields = cdr_fields.ImageFields


class PlainStamp(NamedTuple):
    """A builtin_interfaces/Time's fields, without rclpy's message (its setters' checks)."""

    sec: int
    nanosec: int


class PlainHeader(NamedTuple):
    """A std_msgs/Header's fields: what the serialized writers (``cdr_messages``) read."""

    stamp: PlainStamp
    frame_id: str


def image_header(image: ImageFields) -> PlainHeader:
    """Return the header of an image read by ``cdr_fields.image``."""
    return PlainHeader(PlainStamp(image.sec, image.nanosec), image.frame_id)


def header_msg(header: Any) -> Header:
    """Return ``header`` (a Header or :class:`PlainHeader`) as a std_msgs/Header."""
    if isinstance(header, Header):
        return header
    return Header(stamp=Time(sec=header.stamp.sec, nanosec=header.stamp.nanosec),
                  frame_id=header.frame_id)


def subscribe_camera(node: Any, image_topic: str, compressed: bool,
                     on_image: Callable[[ImageFields], None], on_info: Callable[[tuple], None],
                     qos: tuple[Any, Any], warn: Callable[[str, str], None], **kwargs: Any
                     ) -> None:
    """
    Subscribe a camera's image (``qos[0]``) and ``topics.CAMERA_INFO`` (``qos[1]``).

    Both read from their bytes (``cdr_fields.image``: the pixels a view of the message's,
    not copied; ``cdr_fields.camera_info``); a CompressedImage is decoded into an Image
    first. A message neither reader nor rclpy's decoder reads is one line to ``warn(kind,
    text)``, and dropped. ``kwargs``: ``create_subscription``'s (event_callbacks).
    """
    if compressed:
        node.create_subscription(CompressedImage, image_topic, lambda m: on_image(
            cdr_fields.image_generic(image_of_compressed(m))), qos[0], **kwargs)
    else:
        subscribe_fields(node, Image, image_topic, on_image, qos[0],
                         lambda text: warn("image:unreadable", text), **kwargs)
    subscribe_fields(node, CameraInfo, topics.CAMERA_INFO, on_info, qos[1],
                     lambda text: warn("info", text), **kwargs)


# ---- line_features ----------------------------------------------------------------------------
def fill_line_features(msg: PointStamped, features: Features) -> PointStamped:
    """Write ``features`` into ``msg``'s point (a reused message keeps its header)."""
    msg.point.x, msg.point.y, msg.point.z = features.rho, features.theta, features.confidence
    return msg


def line_features_msg(header: Any, features: Features) -> PointStamped:
    """Build a ``line_features`` message with ``header`` (the image's)."""
    msg = PointStamped()
    msg.header = header
    return fill_line_features(msg, features)


def line_features_of(msg: PointStamped) -> Features:
    """Read a ``line_features`` message (values as they came; see :attr:`Features.found`)."""
    p = msg.point
    return Features(p.x, p.y, p.z)


# ---- curve_features ---------------------------------------------------------------------------
def curve_features_msg(header: Any, features: Features) -> TwistWithCovarianceStamped:
    """Build a ``curve_features`` message with ``header`` (the image's)."""
    msg = TwistWithCovarianceStamped()
    msg.header = header_msg(header)
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = features.rho, features.theta, features.kappa
    ang.x = features.confidence
    ang.y = 1.0 if features.path_end else 0.0
    cov = [0.0] * 36
    block = features.covariance or (math.nan,) * 9
    for i in range(3):
        cov[6 * i:6 * i + 3] = (float(c) for c in block[3 * i:3 * i + 3])
    msg.twist.covariance = cov
    return msg


def curve_features_of(msg: TwistWithCovarianceStamped) -> Features:
    """Read a ``curve_features`` message."""
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    cov = msg.twist.covariance
    block = tuple(float(cov[6 * i + j]) for i in range(3) for j in range(3))
    return Features(lin.x, lin.y, ang.x, lin.z, block, ang.y > 0.5)


# ---- tape_end ---------------------------------------------------------------------------------
def tape_end_of(msg: Range) -> tuple[float, float]:
    """Read a ``tape_end`` message: (arc length to the end [m], inf: none in view; max_range)."""
    return float(msg.range), float(msg.max_range)


def tape_path_of(msg: Path) -> np.ndarray:
    """Read a ``tape_path`` message: (N, 3) x, y [m], yaw [rad] of its poses."""
    return np.array([(p.pose.position.x, p.pose.position.y,
                      2.0 * math.atan2(p.pose.orientation.z, p.pose.orientation.w))
                     for p in msg.poses], dtype=float).reshape(-1, 3)


# the controller's ``feature_input`` -> (message type, topic, reader)
FEATURE_INPUTS: dict[str, tuple[type, str, Callable[[Any], Features]]] = {
    "line": (PointStamped, topics.LINE_FEATURES, line_features_of),
    "curve": (TwistWithCovarianceStamped, topics.CURVE_FEATURES, curve_features_of),
}


# ---- the controller's outputs -----------------------------------------------------------------
def tape_end_msg(header: Any, distance: float, visible: float) -> Range:
    """
    Build a ``tape_end`` message (docs/ros_interfaces.md).

    range: arc length from the reference point to the tape's visible end, +inf when the tape
    runs on out of view, NaN without a tape; max_range: the visible length ahead [m].
    """
    return Range(header=header, radiation_type=Range.INFRARED, field_of_view=0.0,
                 min_range=0.0, max_range=float(visible), range=float(distance))


def tape_path_msg(header: Any, path_xyyaw: np.ndarray, frame_id: str = "base_link") -> Path:
    """Build a ``tape_path`` message: poses (x, y, yaw) in ``frame_id``, the image's stamp."""
    header = Header(stamp=header.stamp, frame_id=frame_id)
    poses = [PoseStamped(header=header, pose=Pose(
        position=Point(x=float(x), y=float(y)),
        orientation=Quaternion(z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))))
        for x, y, yaw in path_xyyaw]
    return Path(header=header, poses=poses)


def torques_msg(torques: Iterable[float]) -> Float64MultiArray:
    """Build a ``wheel_torques`` message [tau_left, tau_right]."""
    return Float64MultiArray(data=[float(t) for t in torques])


def cmd_vel_msg(stamp: Time, frame_id: str, cmd: Sequence[float]) -> TwistStamped:
    """Build a ``cmd_vel`` message: linear.x = v [m/s], angular.z = w [rad/s]."""
    twist = TwistStamped()
    twist.header.stamp = stamp
    twist.header.frame_id = frame_id
    twist.twist.linear.x, twist.twist.angular.z = map(float, cmd)
    return twist


def state_msg(stamp: Time, names: Sequence[str], values: dict[str, float]) -> JointState:
    """Build a ``controller/state`` message: ``position[i]`` is ``names[i]`` (NaN if absent)."""
    state = JointState()
    state.header.stamp = stamp
    state.name = list(names)
    state.position = [float(values.get(k, math.nan)) for k in names]
    return state


# ---- the visualizer's markers ---------------------------------------------------------------
def marker_msg(shape: Shape, frame_id: str, stamp: Any, points: Any = None) -> Marker:
    """
    Return one shape as a Marker (id 0 of its namespace); no points: a DELETE.

    ``points``: the shape's points already as ``geometry_msgs/Point`` (kept by the caller).
    """
    m = Marker(ns=shape.ns, id=0, frame_locked=False)
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.pose.orientation.w = 1.0
    if not shape.points:
        m.action = Marker.DELETE
        return m
    m.action = Marker.ADD
    if shape.kind == ARROW:
        m.type = Marker.ARROW
        m.scale.x, m.scale.y, m.scale.z = shape.width, 2.5 * shape.width, 3.0 * shape.width
    else:
        m.type = Marker.LINE_STRIP
        m.scale.x = shape.width
    m.color.r, m.color.g, m.color.b, m.color.a = shape.color
    m.points = points if points is not None else [
        Point(x=float(x), y=float(y), z=float(z)) for x, y, z in shape.points]
    return m


# ---- compressed camera images ---------------------------------------------------------------
def compressed_image_msg(header: Any, data: Any, width: int, height: int, step: int,
                         encoding: str, fmt: str = "png") -> CompressedImage:
    """Compress a raw image buffer into a CompressedImage with ``header`` (png or jpeg)."""
    out_format, payload = image_codec.encode(data, width, height, step, encoding, fmt)
    return CompressedImage(header=header, format=out_format, data=payload)


def image_of_compressed(msg: CompressedImage) -> Image:
    """
    Decode a CompressedImage into the Image the detector reads (same header).

    An undecodable payload gives a 1 x 1 Image whose ``encoding`` says why, so the detector
    reports it in one line (unusable image) and publishes "no line".
    """
    try:
        raw = image_codec.decode(msg.format, bytes(msg.data))
    except image_codec.ImageCodecError as exc:
        return Image(header=msg.header, height=1, width=1, step=1, encoding=f"compressed: {exc}")
    return Image(header=msg.header, height=raw.height, width=raw.width, step=raw.step,
                 encoding=raw.encoding, data=raw.data)
