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
What the nodes moved out of their shells, checked without DDS.

Warnings per kind, the detector's hints and camera input, the simulator's start gate and
lockstep counters, the detector's and the controller's health windows.
"""
from __future__ import annotations

from sim_node.start_gate import StartGate
from visionpf_ros.core.monitoring.health import (ControllerHealth, DetectorHealth,
                                                 LockstepHealth, WarningThrottle, key_values)
from visionpf_ros.core.vision import detector_hints as hints
from visionpf_ros.core.vision.detector_input import CameraInput
from visionpf_ros.core.line_detection import DetectorConfig


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_warnings_are_throttled_per_kind() -> None:
    clock = FakeClock()
    throttle = WarningThrottle(2.0, clock)
    assert throttle.due("qos") and throttle.due("size")  # a second kind is not held back
    assert not throttle.due("qos")
    clock.t += 1.9
    assert not throttle.due("qos")
    clock.t += 0.2
    assert throttle.due("qos")
    assert throttle.due("hint", 30.0) and not throttle.due("hint", 30.0)


def test_camera_height_advice_names_the_implied_height() -> None:
    config = DetectorConfig(camera_height=1.0, tape_width_m=0.05)
    assert hints.camera_height_advice(config, None) == ""
    text = hints.camera_height_advice(config, 0.5)
    assert "2.00x as wide" in text and "about 0.50 m above the floor" in text
    # a tape tracked 9 % wider in the bends of config/track.yaml (truly 1.0 m up): no advice
    assert hints.camera_height_advice(config, 0.92) == ""
    assert hints.camera_height_advice(config, 1.15) == ""
    assert "about 1.30 m" in hints.camera_height_advice(config, 1.3)


def test_transport_hint_once_and_only_for_large_best_effort_frames_without_a_profile() -> None:
    big = hints.SHM_SEGMENT_BYTES + 1
    assert hints.TransportHint().check(big, "reliable", {}) == ""
    assert hints.TransportHint().check(hints.SHM_SEGMENT_BYTES, "best_effort", {}) == ""
    with_profile = hints.TransportHint()
    assert with_profile.check(big, "best_effort", {hints.PROFILES_VARIABLE: "x.xml"}) == ""
    hint = hints.TransportHint()
    assert "without a Fast DDS profile" in hint.check(big, "best_effort", {})
    assert hint.check(big, "best_effort", {}) == ""  # once


class Pipeline:
    """The part of FeaturePipeline that CameraInput calls."""

    def __init__(self, problem: str = "", view: str = "") -> None:
        self.problem = problem
        self.view = view
        self.prepared = 0

    def prepare(self, _intrinsics) -> str:
        self.prepared += 1
        return self.problem

    def view_problem(self) -> str:
        return self.view


KEY = (640, 480, (160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0), (0.0,) * 5,
       "plumb_bob", 0, 0, 0, 0)


def test_camera_input_validates_prepares_once_and_names_the_problem() -> None:
    pipeline = Pipeline()
    camera = CameraInput(pipeline, "camera/camera_info")
    assert not camera.received and "no CameraInfo received" in camera.problem
    assert camera.frame_problem(640, 480) == camera.problem
    assert camera.update(KEY) == ("", "", False)
    assert camera.received and camera.intrinsics.width == 640 and camera.problem == ""
    camera.update(KEY)
    assert pipeline.prepared == 1  # a repeated CameraInfo costs a comparison
    assert camera.frame_problem(640, 480) == ""
    assert camera.frame_problem(320, 240) == "image 320x240 does not match CameraInfo 640x480"
    kind, text, error = camera.update(KEY[:2] + ((0.0,) * 9,) + KEY[3:])
    assert (kind, error) == ("info", False) and "invalid CameraInfo" in text
    assert camera.intrinsics is None and "invalid CameraInfo" in camera.problem


def test_camera_input_reports_a_mount_that_does_not_fit_once() -> None:
    camera = CameraInput(Pipeline("the floor is behind the camera"), "camera/camera_info")
    kind, text, error = camera.update(KEY)
    assert (kind, error) == ("mount", True) and "does not fit: the floor is behind" in text
    other = KEY[:1] + (481,) + KEY[2:]
    assert camera.update(other)[1] == ""  # the same problem again: said once


def test_camera_input_warns_once_about_a_view_too_narrow_for_the_tape() -> None:
    camera = CameraInput(Pipeline(view="the camera sees 0.120 m of floor across"),
                         "camera/camera_info")
    kind, text, error = camera.update(KEY)
    assert (kind, error) == ("view", False) and "0.120 m of floor across" in text
    assert camera.intrinsics is not None and camera.problem == ""  # frames are still measured
    assert camera.update(KEY[:1] + (481,) + KEY[2:])[1] == ""  # the same problem: said once


def test_start_gate_opens_when_ready_or_after_its_timeout_with_a_warning() -> None:
    clock = FakeClock()
    ready = [False]
    gate = StartGate(lambda: ready[0], 10.0, "recorder", clock)
    assert gate.open() == (False, "")
    clock.t += 9.0
    assert gate.open() == (False, "")
    ready[0] = True
    assert gate.open() == (True, "")
    late = StartGate(lambda: False, 10.0, "recorder", clock)
    late.open()
    clock.t += 10.0
    may_start, warning = late.open()
    assert may_start and "recorder not ready after 10.0 s: starting anyway" in warning


def test_lockstep_health_counts_waits_and_timeouts_per_window() -> None:
    clock = FakeClock()
    health = LockstepHealth(0, clock)
    health.wait_begins("features")
    clock.t += 0.25
    health.wait_ends()
    health.wait_begins("torque")
    health.timed_out()
    clock.t += 0.75
    health.wait_ends()
    status = health.status("sim_node: simulation", "lockstep", 2_000_000_000, False)
    values = key_values(status)
    assert values["lockstep feature waits"] == "1" and values["lockstep torque waits"] == "1"
    assert values["lockstep timeouts"] == "1" and values["real-time factor"] == "2"
    assert values["lockstep wait [% of wall]"] == "100" and "1 lockstep timeouts" in status.message
    values = key_values(health.status("s", "lockstep", 2_000_000_000, True))
    assert values["lockstep timeouts"] == "0" and values["finished"] == "true"


def test_detector_and_controller_health_windows() -> None:
    detector = DetectorHealth()
    detector.frame(1.0, 0.002, True, 0.9, "")
    detector.frame(1.1, 0.004, False, 0.0, "no edges")
    values = key_values(detector.status("d", 1.2, ""))
    assert values["frames"] == "2" and values["frames with a line"] == "1"
    assert values["last no-line reason"] == "no edges"
    assert key_values(detector.status("d", 2.2, ""))["frames with a line"] == "0"

    controller = ControllerHealth()
    for k in range(10):
        controller.tick(0.01 * k, {"saturated": float(k < 5), "adapting": 1.0})
    config = type("Config", (), {
        "settings": type("S", (), {"control_period": 0.01})(),
        "controller": type("C", (), {"mode": type("M", (), {"value": "adaptive"})()})()})()
    status = controller.status("c", 0.1, "active", config)
    values = key_values(status)
    assert values["saturated ticks [%]"] == "50" and values["adapting ticks [%]"] == "100"
    assert values["safety"] == "not configured" and values["mode"] == "adaptive"
