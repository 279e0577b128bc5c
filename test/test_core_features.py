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
The features of a frame and their messages: one "no line", the same numbers on the wire.

``Features`` (core) says what a line is; ``visionpf_ros.nodes.messages`` writes and reads the
``line_features`` and ``curve_features`` layouts of the README's topic table; the simulator's
true features use the same layout with confidence 1.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from std_msgs.msg import Header

from visionpf_ros.core.line_detection import CurveMeasurement, LineMeasurement
from visionpf_ros.core.vision.features import NO_LINE, Features
from visionpf_ros.nodes import messages


def header(sec: int = 7, nanosec: int = 250_000_000, frame: str = "camera_optical_frame"):
    h = Header(frame_id=frame)
    h.stamp.sec, h.stamp.nanosec = sec, nanosec
    return h


def test_no_line_is_nan_nan_zero_and_not_found() -> None:
    for features in (NO_LINE, Features.none(), Features.of_line(LineMeasurement.none("dark"))):
        assert math.isnan(features.rho) and math.isnan(features.theta)
        assert features.confidence == 0.0 and not features.found
    curve = Features.of_curve(CurveMeasurement.none("short", path_end=True))
    assert math.isnan(curve.kappa) and curve.confidence == 0.0 and curve.path_end
    assert all(math.isnan(c) for c in curve.covariance) and not curve.found


@pytest.mark.parametrize("rho, theta, confidence, found", [
    (0.2, -0.1, 0.9, True), (0.2, -0.1, 0.0, False), (math.nan, 0.1, 0.8, False),
    (0.1, math.inf, 0.8, False), (0.1, 0.2, math.nan, False)])
def test_found_needs_a_confidence_and_finite_numbers(rho, theta, confidence, found) -> None:
    assert Features(rho, theta, confidence).found is found


def test_a_measured_line_keeps_its_numbers() -> None:
    f = Features.of_line(LineMeasurement(True, rho=0.25, theta=-0.5, confidence=0.75))
    assert (f.rho, f.theta, f.confidence, f.kappa) == (0.25, -0.5, 0.75, 0.0) and f.found


def test_line_features_on_the_wire() -> None:
    msg = messages.line_features_msg(header(), Features(0.25, -0.5, 0.75))
    assert (msg.point.x, msg.point.y, msg.point.z) == (0.25, -0.5, 0.75)
    assert msg.header.frame_id == "camera_optical_frame" and msg.header.stamp.sec == 7
    assert messages.line_features_of(msg) == Features(0.25, -0.5, 0.75)
    assert messages.stamp_seconds(msg.header.stamp) == 7.25
    assert messages.stamp_ns(msg.header.stamp) == 7_250_000_000
    none = messages.line_features_msg(header(), NO_LINE)
    assert math.isnan(none.point.x) and math.isnan(none.point.y) and none.point.z == 0.0
    assert not messages.line_features_of(none).found


def test_curve_features_on_the_wire() -> None:
    cov = np.arange(9.0).reshape(3, 3) * 1e-3
    curve = CurveMeasurement(True, rho=0.1, theta=0.2, kappa=-0.3, confidence=0.6,
                             covariance=cov, path_end=True)
    msg = messages.curve_features_msg(header(), Features.of_curve(curve))
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    assert (lin.x, lin.y, lin.z, ang.x, ang.y) == (0.1, 0.2, -0.3, 0.6, 1.0)
    full = np.asarray(msg.twist.covariance).reshape(6, 6)
    assert np.array_equal(full[:3, :3], cov) and not full[3:, :].any() and not full[:, 3:].any()
    back = messages.curve_features_of(msg)
    assert (back.rho, back.theta, back.kappa, back.confidence, back.path_end) == (
        0.1, 0.2, -0.3, 0.6, True)
    none = messages.curve_features_msg(header(), Features.of_curve(CurveMeasurement.none("x")))
    lin, ang = none.twist.twist.linear, none.twist.twist.angular
    assert all(math.isnan(v) for v in (lin.x, lin.y, lin.z)) and (ang.x, ang.y) == (0.0, 0.0)
    full = np.asarray(none.twist.covariance).reshape(6, 6)
    assert np.isnan(full[:3, :3]).all() and not full[3:, :].any()


def test_the_simulators_true_features_use_the_same_layout() -> None:
    from sim_node.messages import SensorMessages
    from visionpf_ros.core.geometry.camera import CameraIntrinsics

    msgs = SensorMessages(CameraIntrinsics(64, 48, 40.0, 40.0, 31.5, 23.5), "mono8")
    truth, _info, _image = msgs.fill_camera(header().stamp, bytes(64 * 48), (0.3, -0.2))
    assert messages.line_features_of(truth) == Features(0.3, -0.2, 1.0)
