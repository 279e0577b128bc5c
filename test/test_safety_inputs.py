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
Issue 14, item 8: implausible inputs are rejected, not steered on.

CameraInfo with fx = 1e-6 or 1e-300 gave rho = 4e7 (5e299) at confidence 1.0 and 4.4 N m of
torque; a confidence of 5.0 counted as valid; odometry in an unexpected frame drew no
warning. Core checks first, then the same through the real nodes.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry

from _controller_helpers import TICK_NS, Driver, connect, settle, sim_params, tick, time_msg
from _detector_helpers import pose_for_features, render
from conftest import make_executor
from test_detector_node import Rig, camera_info, image_msg
from visionpf_ros.core.geometry.camera import validate_camera_info
from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor
from visionpf_ros.nodes.controller import ControllerNode

K = (160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0)


def k_with(fx: float, fy: float = 160.0) -> tuple[float, ...]:
    return (fx, 0.0, 319.5, 0.0, fy, 239.5, 0.0, 0.0, 1.0)


@pytest.mark.parametrize("fx, fy, match", [
    (1e-6, 160.0, r"fx = 1e-06 px on 640 px is a 180 deg field of view, outside \[0.1, 179\]"),
    (1e-300, 160.0, r"fx = 1e-300 px on 640 px is a 180 deg field of view"),
    (160.0, 1e-6, r"fy = 1e-06 px on 480 px"),
    (1e9, 160.0, r"fx = 1e\+09 px on 640 px is a 3.667e-05 deg field of view"),
])
def test_implausible_focal_lengths_are_rejected(fx, fy, match) -> None:
    with pytest.raises(ValueError, match=match):
        validate_camera_info(640, 480, k_with(fx, fy))


def test_plausible_focal_lengths_pass() -> None:
    assert validate_camera_info(640, 480, K).fx == 160.0
    assert validate_camera_info(640, 480, k_with(2.9)).fx == 2.9  # 179 deg is the edge
    assert validate_camera_info(640, 480, k_with(3e5)).fx == 3e5   # a 0.12 deg telescope


def supervisor(**values) -> ControllerSupervisor:
    sup = ControllerSupervisor(PARAMETERS.build(values))
    assert sup.on_odometry(0.1, 0.3, 0.0, 0.1) is None
    assert sup.on_features(0.1, 0.2, 0.1, 1.0, 0.1) is None
    return sup


@pytest.mark.parametrize("confidence", [5.0, 1.0 + 1e-9, -1.0, math.inf])
def test_confidence_outside_0_1_is_not_a_measurement(confidence) -> None:
    sup = supervisor()
    anchor = sup.predictor.anchor
    reason = sup.on_features(0.2, 0.9, 0.5, confidence, 0.2)
    assert reason == f"line features with confidence {confidence} outside [0, 1]: ignored"
    assert sup.predictor.anchor == anchor and not sup.line_lost


@pytest.mark.parametrize("rho", [4e7, 5e299, -21.0])
def test_rho_beyond_what_a_camera_can_see_is_ignored(rho) -> None:
    sup = supervisor()
    anchor = sup.predictor.anchor
    reason = sup.on_features(0.2, rho, 0.1, 1.0, 0.2)
    assert reason.startswith(f"line features with |rho| = {abs(rho):.3g} above rho_limit 20.0")
    assert sup.predictor.anchor == anchor
    r = sup.step(0.2)
    assert max(abs(x) for x in r.torques) < 1.0  # steering on the last plausible frame
    assert sup.on_features(0.3, 19.0, 0.1, 1.0, 0.3) is None  # within the limit: used


def test_odometry_frames_are_checked_once_per_pair() -> None:
    sup = supervisor(odometry_frame="odom", base_frame="base_link")
    assert sup.check_odometry_frames("odom", "base_link") is None
    text = sup.check_odometry_frames("map", "base_link")
    assert text == ("odometry in frame 'map' -> 'base_link', expected 'odom' -> 'base_link' "
                    "(odometry_frame, base_frame): using its twist as the body twist "
                    "(reported once)")
    assert sup.check_odometry_frames("map", "base_link") is None
    assert "'odom' -> 'camera'" in sup.check_odometry_frames("odom", "camera")


def test_detector_node_rejects_a_tiny_focal_length(ros_module_context) -> None:
    rig = Rig(ros_module_context)
    try:
        good = image_msg(render(*pose_for_features(0.2, 0.1)), stamp=1)
        info = camera_info(k=k_with(1e-6))
        info.header = good.header
        rig.pub_info.publish(info)
        rig.spin_until(lambda: any("invalid CameraInfo" in w for w in rig.warnings), 2.0)
        out = rig.send(good, info=None)
        assert math.isnan(out.point.x) and out.point.z == 0.0  # no line, never rho = 4e7
        assert any("fx = 1e-06 px on 640 px" in w for w in rig.warnings)
        out = rig.send(image_msg(render(*pose_for_features(0.2, 0.1)), stamp=2))  # valid again
        assert out.point.x == pytest.approx(0.2, abs=0.01) and out.point.z > 0.5
    finally:
        rig.close()


def test_controller_node_warns_once_about_odometry_frames(ros_module_context, capfd) -> None:
    executor = make_executor(ros_module_context)
    driver = Driver(ros_module_context, name="inputs_driver")
    node = ControllerNode(context=ros_module_context, parameter_overrides=sim_params(),
                          autostart=True)
    try:
        executor.add_node(driver)
        executor.add_node(node)
        connect(executor, driver, node)
        for k in range(1, 8):
            msg_ns = k * TICK_NS
            driver.publish_features(msg_ns, 0.2, 0.1, 5.0)  # invalid confidence: ignored
            msg = Odometry()
            msg.header.stamp = time_msg(msg_ns)
            msg.header.frame_id, msg.child_frame_id = "map", "base_footprint"
            msg.twist.twist.linear.x = 0.3
            driver.odom_pub.publish(msg)
            settle(executor, 0.0)
            tick(executor, driver, node, msg_ns)
        settle(executor, 0.05)
        assert node.supervisor.predictor.anchor is None  # the 5.0 frames were not used
        err = capfd.readouterr().err
        assert err.count("odometry in frame 'map' -> 'base_footprint'") == 1
        assert "confidence 5.0 outside [0, 1]: ignored" in err
        assert np.isfinite(driver.torques).all()
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        driver.destroy_node()
