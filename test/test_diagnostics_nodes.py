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
/diagnostics of the detector and the recorder, spun in an executor with real messages.

The detector's status turns WARN ("no line: <reason>") when a frame without a line arrives and
back to OK when the line returns; the recorder's counts what it wrote.
"""
from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64MultiArray

from _detector_helpers import pose_for_features, render
from _polling import poll
from conftest import make_executor
from visionpf_ros import topics
from visionpf_ros.nodes.line_detector import LineDetectorNode
from visionpf_ros.nodes.recorder import RecorderNode

OK, WARN = DiagnosticStatus.OK, DiagnosticStatus.WARN


def _camera_info() -> CameraInfo:
    return CameraInfo(width=640, height=480, k=[160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0, 0, 1.0],
                      d=[0.0] * 5, distortion_model="plumb_bob")


def _image(img: np.ndarray, sec: int) -> Image:
    msg = Image(height=img.shape[0], width=img.shape[1], encoding="mono8", step=img.shape[1])
    msg.header.stamp.sec = sec
    msg.header.frame_id = "camera_optical_frame"
    msg.data = img.tobytes()
    return msg


class Listener:
    """A node collecting /diagnostics statuses by name."""

    def __init__(self, context) -> None:
        self.node = Node("diagnostics_listener", context=context)
        self.statuses: list[DiagnosticStatus] = []
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS,
                                      lambda m: self.statuses.extend(m.status), 10)

    def latest(self, name: str) -> DiagnosticStatus | None:
        for s in reversed(self.statuses):
            if s.name == name:
                return s
        return None


def _spin_until(executor, done, timeout, each=None) -> bool:
    """Poll ``done()``; between two looks call ``each()`` (if given) and spin ``executor``."""
    def step() -> None:
        if each is not None:
            each()
        executor.spin_once(timeout_sec=0.05)
    return poll(done, timeout, spin=step, period=0.0)


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.slow
def test_detector_warns_when_the_line_is_lost_and_clears_when_it_returns(ros_context):
    detector = LineDetectorNode(context=ros_context)
    listener = Listener(ros_context)
    driver = Node("diagnostics_driver", context=ros_context)
    qos = QoSProfile(depth=5)
    pub_image = driver.create_publisher(Image, topics.IMAGE, qos)
    pub_info = driver.create_publisher(CameraInfo, topics.CAMERA_INFO, qos)
    executor = make_executor(ros_context)
    for n in (detector, listener.node, driver):
        executor.add_node(n)
    name = "line_detector: line detection"
    with_line = render(*pose_for_features(0.2, 0.3), "clean")
    without = np.full_like(with_line, with_line.max())  # bare floor
    sec = [0]

    def feed(img):
        def publish():
            sec[0] += 1
            pub_info.publish(_camera_info())
            pub_image.publish(_image(img, sec[0]))
        return publish

    def level_after(level, message_start):
        def done():
            s = listener.latest(name)
            return s is not None and s.level == level and \
                s.message.startswith(message_start)
        return done

    try:
        assert _spin_until(executor, lambda: pub_image.get_subscription_count() > 0, 5.0)
        assert _spin_until(executor, level_after(OK, "line in view"), 10.0, feed(with_line))
        ok = listener.latest(name)
        assert ok.hardware_id == "/line_detector"
        values = _values(ok)
        assert values["line in view"] == "true" and float(values["frame rate [Hz]"]) > 0.0
        assert float(values["processing mean [ms]"]) > 0.0 and values["camera_info"] == "ok"
        assert float(values["confidence last"]) > 0.5

        assert _spin_until(executor, level_after(WARN, "no line: "), 10.0, feed(without))
        lost = listener.latest(name)
        assert _values(lost)["line in view"] == "false"
        assert _values(lost)["last no-line reason"] == lost.message[len("no line: "):]

        assert _spin_until(executor, level_after(OK, "line in view"), 10.0, feed(with_line))
    finally:
        executor.shutdown()
        for n in (detector, listener.node, driver):
            n.destroy_node()


def test_recorder_reports_messages_bytes_and_its_bag(ros_context, tmp_path):
    recorder = RecorderNode(context=ros_context, parameter_overrides=[], cli_args=[
        "--ros-args", "-p", f"bag_dir:={tmp_path / 'bag'}", "-p", "flush_period:=0.1"])
    listener = Listener(ros_context)
    driver = Node("diagnostics_driver", context=ros_context)
    pub = driver.create_publisher(Float64MultiArray, topics.WHEEL_TORQUES, 10)
    executor = make_executor(ros_context)
    for n in (recorder, listener.node, driver):
        executor.add_node(n)
    name = "recorder: recording"

    def recorded():
        s = listener.latest(name)
        return s is not None and int(_values(s)["bytes received"]) > 0 \
            and int(_values(s)["bytes on disk"]) > 0

    try:
        assert _spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0)
        assert _spin_until(executor, recorded, 10.0,
                           lambda: pub.publish(Float64MultiArray(data=[0.1, 0.2])))
        status = listener.latest(name)
        assert status.level == OK and status.message == "recording"
        values = _values(status)
        assert int(values["topics"]) >= 1 and values["bag"].endswith("bag_0.mcap")
        assert values["messages dropped"] == "0" and values["write errors"] == "0"
    finally:
        executor.shutdown()
        for n in (recorder, listener.node, driver):
            n.destroy_node()
