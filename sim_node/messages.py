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
The simulator's outgoing messages, built once and refilled every period (no rclpy).

Building an Odometry (two 36-element covariance arrays) costs more than publishing it, so
each message is reused. Frames: odometry in ``odom`` (child ``base_link``), ground truth in
``world``, camera messages and true features in ``camera_optical_frame``.
"""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PointStamped, PoseStamped, Quaternion
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CameraInfo, Image

from visionpf_ros.core.geometry.camera import CameraIntrinsics

from .config import NS_PER_S
from .odometry import OdometrySample

OPTICAL_FRAME = "camera_optical_frame"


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
        self.truth.point.z = 1.0  # confidence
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

    def fill_path_error(self, t: TimeMsg, error: tuple[float, float, float]) -> PointStamped:
        """Fill path error: x = signed cross-track [m], y = heading error [rad], z = arc s [m]."""
        msg = self.path_error
        msg.header.stamp = t
        msg.point.x, msg.point.y, msg.point.z = error
        return msg

    def fill_camera(self, t: TimeMsg, image_bytes: bytes,
                    features: tuple[float, float]) -> tuple[PointStamped, CameraInfo, Image]:
        """Return (true features, camera info, image), all stamped ``t``."""
        self.image.header.stamp = self.info.header.stamp = self.truth.header.stamp = t
        self.image.data = image_bytes
        self.truth.point.x, self.truth.point.y = features
        return self.truth, self.info, self.image
