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
The simulator's outgoing messages, built once and refilled every period, and their publishers.

Building an Odometry (two 36-element covariance arrays) costs more than publishing it, so
each message is reused. Frames: odometry in ``odom`` (child ``base_link``), ground truth in
``world``, camera messages and true features in ``camera_optical_frame``. The true features
are ``line_features`` (``visionpf_ros.nodes.messages``) with confidence 1.
"""
from __future__ import annotations

import math

from typing import Any

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PointStamped, PoseStamped, Quaternion
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from visionpf_ros import topics
from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.vision.features import Features
from visionpf_ros.nodes.messages import compressed_image_msg, fill_line_features

from .config import NS_PER_S, SimConfig
from .odometry import OdometrySample
from .simulation import Sensors

OPTICAL_FRAME = "camera_optical_frame"
PUBLISHED = ((Odometry, topics.ODOM), (PoseStamped, topics.GROUND_TRUTH_POSE),
             (PointStamped, topics.GROUND_TRUTH_FEATURES),
             (PointStamped, topics.GROUND_TRUTH_PATH_ERROR), (Image, topics.IMAGE),
             (CameraInfo, topics.CAMERA_INFO), (ClockMsg, topics.CLOCK))


def stamp(t_ns: int) -> TimeMsg:
    return TimeMsg(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def stamp_ns(t: TimeMsg) -> int:
    return t.sec * NS_PER_S + t.nanosec


def set_yaw(q: Quaternion, yaw: float) -> None:
    """Return a rotation about z by ``yaw`` [rad]."""
    q.z, q.w = math.sin(yaw / 2), math.cos(yaw / 2)


def camera_info(k: CameraIntrinsics) -> CameraInfo:
    """Build the CameraInfo of an ideal (unrectified = rectified) plumb_bob camera."""
    info = CameraInfo(width=k.width, height=k.height, distortion_model="plumb_bob")
    info.header.frame_id = OPTICAL_FRAME
    info.d = [float(c) for c in k.distortion] + [0.0] * (5 - len(k.distortion))
    info.k = [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]
    info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info.p = [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return info


class SensorMessages:
    """One reused message per topic; the fill methods return it stamped."""

    def __init__(self, intrinsics: CameraIntrinsics, encoding: str) -> None:
        self.clock_msg = ClockMsg()
        self.odom = Odometry(child_frame_id="base_link")
        self.odom.header.frame_id = "odom"
        self.set_twist_variance(0.0, 0.0)
        self.pose = PoseStamped()
        self.pose.header.frame_id = "world"
        self.truth = PointStamped()
        self.truth.header.frame_id = OPTICAL_FRAME
        self.path_error = PointStamped()
        self.path_error.header.frame_id = "world"
        k = intrinsics
        self.image = Image(height=k.height, width=k.width, encoding=encoding, is_bigendian=0,
                           step=k.width * (1 if encoding == "mono8" else 3))
        self.image.header.frame_id = OPTICAL_FRAME
        self.info = camera_info(intrinsics)

    def set_twist_variance(self, var_v: float, var_w: float) -> None:
        cov = [0.0] * 36
        cov[0], cov[35] = var_v, var_w
        self.odom.twist.covariance = cov

    def clock(self, t_ns: int) -> ClockMsg:
        self.clock_msg.clock = stamp(t_ns)
        return self.clock_msg

    def fill_odometry(self, t: TimeMsg, o: OdometrySample) -> Odometry:
        msg = self.odom
        msg.header.stamp = t
        msg.pose.pose.position.x, msg.pose.pose.position.y = o.x, o.y
        set_yaw(msg.pose.pose.orientation, o.yaw)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = o.v, o.w
        return msg

    def fill_pose(self, t: TimeMsg, pose: tuple[float, float, float]) -> PoseStamped:
        msg = self.pose
        msg.header.stamp = t
        msg.pose.position.x, msg.pose.position.y = pose[0], pose[1]
        set_yaw(msg.pose.orientation, pose[2])
        return msg

    def fill_path_error(self, t: TimeMsg, error: tuple[float, float, float],
                        flag: str = "") -> PointStamped:
        """
        Fill path error: x = signed cross-track [m], y = heading error [rad], z = arc s [m].

        Past an open end x = y = NaN and the frame is ``world/<flag>`` (past_end,
        before_start; docs/ros_interfaces.md).
        """
        msg = self.path_error
        msg.header.stamp = t
        msg.header.frame_id = f"world/{flag}" if flag else "world"
        msg.point.x, msg.point.y, msg.point.z = error
        return msg

    def fill_camera(self, t: TimeMsg, image_bytes: bytes,
                    features: tuple[float, float]) -> tuple[PointStamped, CameraInfo, Image]:
        """Return (true features, camera info, image), all stamped ``t``."""
        self.image.header.stamp = self.info.header.stamp = self.truth.header.stamp = t
        self.image.data = image_bytes
        fill_line_features(self.truth, Features(*features, confidence=1.0))
        return self.truth, self.info, self.image


class SensorOutputs:
    """One publisher and one reused message per topic the simulator publishes."""

    def __init__(self, node: Any, config: SimConfig, qos: Any, namespace: str = "") -> None:
        """``namespace``: a fleet's robot: its topics in ``/namespace``, and no /clock."""
        # A reliable, volatile publisher matches every subscriber but a transient-local one,
        # so the publishers go without QoS-event handlers: each is one more entity in every
        # executor wait, which lockstep pays several times per control period.
        from rclpy.event_handler import PublisherEventCallbacks  # the core fidelity has no node

        no_events = PublisherEventCallbacks(use_default_callbacks=False)
        where = "/" + namespace.strip("/")

        def name(topic: str) -> str:  # a fleet robot's topics in its namespace
            return topics.absolute(topic, where) if namespace else topic

        # image_transport compressed: the camera goes out as CompressedImage instead
        self.compressed_format = (config.compressed_format
                                  if config.image_transport == "compressed" else "")
        # image_transport's name: the (remapped) raw topic + /compressed
        self.image_topic = (node.resolve_topic_name(name(topics.IMAGE)) + "/compressed"
                            if self.compressed_format else topics.IMAGE)
        published = PUBLISHED if not self.compressed_format else tuple(
            (CompressedImage, self.image_topic) if topic == topics.IMAGE else (msg_type, topic)
            for msg_type, topic in PUBLISHED)
        self.publishers = {topic: node.create_publisher(msg_type, name(topic), qos,
                                                        event_callbacks=no_events)
                           for msg_type, topic in published
                           if not (namespace and topic == topics.CLOCK)}
        self.messages = SensorMessages(config.intrinsics, config.encoding)

    def subscribers(self, topic: str) -> int:
        """Return how many subscriptions ``topic`` (the camera: as it goes out) has matched."""
        key = self.image_topic if topic == topics.IMAGE else topic
        return self.publishers[key].get_subscription_count()

    def clock(self, t_ns: int) -> None:
        """Publish /clock = ``t_ns``."""
        self.publishers[topics.CLOCK].publish(self.messages.clock(t_ns))

    def sensors(self, s: Sensors) -> bool:
        """Publish what is due at ``s.t_ns``; True if an image went out."""
        pub, msgs, t = self.publishers, self.messages, stamp(s.t_ns)
        if s.odometry is not None:
            pub[topics.ODOM].publish(msgs.fill_odometry(t, s.odometry))
            pub[topics.GROUND_TRUTH_POSE].publish(msgs.fill_pose(t, s.pose))
            pub[topics.GROUND_TRUTH_PATH_ERROR].publish(msgs.fill_path_error(t, s.path_error,
                                                                             s.path_flag))
        if s.image is None:
            return False
        truth, info, image = msgs.fill_camera(t, s.image.tobytes(), s.features)
        pub[topics.GROUND_TRUTH_FEATURES].publish(truth)
        pub[topics.CAMERA_INFO].publish(info)
        if self.compressed_format:
            image = compressed_image_msg(image.header, s.image, image.width, image.height,
                                         image.step, image.encoding, self.compressed_format)
        pub[self.image_topic].publish(image)
        return True
