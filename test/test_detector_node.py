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
LineDetectorNode spun in an executor with real Image / CameraInfo messages.

Features and header, encodings, no line / two lines / border frames, every bad-input case,
parameters, the debug image, QoS and the paper.yaml section.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import CameraInfo, Image, Range

from _detector_helpers import (PAPER_LINE, PX_PER_UNIT, angle_error, pose_for_features, render,
                               true_features)
from conftest import make_executor, spin_until
from visionpf_ros.bringup.params import load_parameter_file, node_parameters
from visionpf_ros.core.geometry.camera import GroundLine, validate_camera_info
from visionpf_ros.core.vision.settings import (LINE_DETECTOR_PARAMETERS, NODE_PARAMETERS,
                                               LineDetectorSettings)
from visionpf_ros.nodes.line_detector import LineDetectorNode

REPO = Path(__file__).resolve().parent.parent
PAPER_YAML = REPO / "config" / "paper.yaml"
YAML_TYPES = {"bool": bool, "int": int, "double": float, "string": str}


def camera_info(width: int = 640, height: int = 480,
                k=(160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0)) -> CameraInfo:
    return CameraInfo(width=width, height=height, k=list(k), d=[0.0] * 5,
                      distortion_model="plumb_bob")


def image_msg(img: np.ndarray, encoding: str = "mono8", stamp: int = 1, pad: int = 0) -> Image:
    h, w = img.shape[:2]
    row = img.reshape(h, -1)
    if pad:
        row = np.hstack((row, np.zeros((h, pad), np.uint8)))
    msg = Image(height=h, width=w, encoding=encoding, step=row.shape[1])
    msg.header.stamp.sec = stamp
    msg.header.frame_id = "camera_optical_frame"
    msg.data = row.tobytes()
    return msg


class Rig:
    """The node under test, a driver node publishing camera topics, and their executor."""

    def __init__(self, context, overrides=(), image_reliability=ReliabilityPolicy.RELIABLE,
                 **node_kwargs) -> None:
        self.node = LineDetectorNode(context=context, parameter_overrides=list(overrides),
                                     **node_kwargs)
        self.warnings: list[str] = []
        real_warning = self.node.get_logger().warning

        def record(message: str, **kw):
            self.warnings.append(message)
            return real_warning(message, **kw)

        self.node.get_logger().warning = record
        self.driver = Node("detector_test_driver", context=context)
        qos = QoSProfile(depth=5, reliability=image_reliability)
        self.pub_image = self.driver.create_publisher(Image, "/camera/image_raw", qos)
        self.pub_info = self.driver.create_publisher(CameraInfo, "/camera/camera_info", qos)
        self.features: list[PointStamped] = []
        self.debug: list[Image] = []
        self.driver.create_subscription(PointStamped, "/line_features", self.features.append, 10)
        self.debug_sub = self.driver.create_subscription(Image, "/line_detector/debug_image",
                                                         self.debug.append, 10)
        self.executor = make_executor(context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.driver)
        self.spin_until(lambda: self.pub_image.get_subscription_count() > 0
                        and self.pub_info.get_subscription_count() > 0)

    def spin_until(self, done, timeout: float = 5.0) -> bool:
        return spin_until(self.executor, done, timeout)

    def send(self, image: Image, info: CameraInfo | None = camera_info(),
             expect: bool = True) -> PointStamped | None:
        """Publish (CameraInfo and) an image; return the /line_features message for it."""
        before = len(self.features)
        if info is not None:
            info.header = image.header
            self.pub_info.publish(info)
            expected = validate_camera_info(info.width, info.height, info.k, info.d,
                                            info.distortion_model)
            self.spin_until(lambda: self.node.intrinsics == expected, 2.0)
        self.pub_image.publish(image)
        got = self.spin_until(lambda: len(self.features) > before, 5.0 if expect else 0.5)
        assert got == expect, \
            "a /line_features message was expected" if expect else "unexpected output"
        return self.features[-1] if got else None

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.driver.destroy_node()


@pytest.fixture
def rig(ros_module_context):
    r = Rig(ros_module_context)
    yield r
    r.close()


def assert_no_line(msg: PointStamped) -> None:
    assert math.isnan(msg.point.x) and math.isnan(msg.point.y) and msg.point.z == 0.0


# ------------------------------------------------------------------------------------- frames
def test_features_and_header_from_a_rendered_frame(rig: Rig) -> None:
    pose = pose_for_features(0.3, 0.4)
    out = rig.send(image_msg(render(*pose, "moderate"), stamp=7))
    rho, theta = true_features(*pose)
    assert out.header.stamp.sec == 7 and out.header.frame_id == "camera_optical_frame"
    assert abs(out.point.x - rho) * PX_PER_UNIT < 0.5
    assert math.degrees(angle_error(out.point.y, theta)) < 0.1
    assert 0.5 < out.point.z <= 1.0
    assert not rig.warnings


@pytest.mark.parametrize("encoding, pad", [("bgr8", 0), ("rgb8", 0), ("bgr8", 64), ("mono8", 32)])
def test_colour_encodings_and_padded_rows(rig: Rig, encoding: str, pad: int) -> None:
    pose = pose_for_features(-0.5, -0.8)
    img = render(*pose, "moderate", encoding="mono8" if encoding == "mono8" else encoding)
    out = rig.send(image_msg(img, encoding, pad=pad))
    rho, theta = true_features(*pose)
    assert abs(out.point.x - rho) * PX_PER_UNIT < 0.5
    assert math.degrees(angle_error(out.point.y, theta)) < 0.1


def test_no_line_two_lines_and_border_frames(rig: Rig) -> None:
    far = GroundLine(0.0, 50.0, 0.0)
    assert_no_line(rig.send(image_msg(render(0.0, 0.0, 0.2, "moderate", lines=(far,)), stamp=1)))
    pose = pose_for_features(0.0, 0.3)
    second = GroundLine(pose[0] + 1.7, pose[1] + 1.2, 2.0)
    out = rig.send(image_msg(render(*pose, "moderate", lines=(PAPER_LINE, second)), stamp=2))
    assert math.degrees(angle_error(out.point.y, 0.3)) < 0.1
    assert abs(out.point.x) * PX_PER_UNIT < 0.5
    pose = pose_for_features(1.95, 0.0)
    out = rig.send(image_msg(render(*pose, "default"), stamp=3))
    assert abs(out.point.x - 1.95) * PX_PER_UNIT < 1.0 and math.degrees(abs(out.point.y)) < 0.2


def test_every_image_gets_exactly_one_output_and_no_stale_numbers(rig: Rig) -> None:
    good = image_msg(render(*pose_for_features(0.2, 0.1)), stamp=1)
    blank = image_msg(np.full((480, 640), 170, np.uint8), stamp=2)
    assert not math.isnan(rig.send(good).point.x)
    assert_no_line(rig.send(blank))
    # One publisher, reliable, in order: an extra output for 1 or 2 would come before 3's.
    rig.send(image_msg(render(*pose_for_features(0.2, 0.1)), stamp=3))
    assert [m.header.stamp.sec for m in rig.features] == [1, 2, 3]


# ------------------------------------------------------------------------------------- bad input
def bad_frames():
    ok = np.full((480, 640), 170, np.uint8)
    yuv = image_msg(ok)
    yuv.encoding = "yuv422"
    short = image_msg(ok)
    short.data = bytes(640 * 480 - 1)
    wrong_step = image_msg(ok)
    wrong_step.step = 600
    zero = Image(height=0, width=0, encoding="mono8", step=0)
    zero.header.stamp.sec = 1
    small = image_msg(np.full((240, 320), 170, np.uint8))
    return {"unsupported encoding": (yuv, "unsupported encoding"),
            "short data": (short, "data length"),
            "step": (wrong_step, "step"), "zero-sized": (zero, "zero-sized"),
            "size mismatch": (small, "does not match CameraInfo")}


@pytest.mark.parametrize("case", list(bad_frames()))
def test_bad_images_give_no_line_and_a_warning(rig: Rig, case: str) -> None:
    msg, text = bad_frames()[case]
    assert_no_line(rig.send(msg))
    assert any(text in w for w in rig.warnings), rig.warnings
    # The node keeps working on the next good frame.
    assert not math.isnan(rig.send(image_msg(render(*pose_for_features(0.1, 0.2)),
                                             stamp=5)).point.x)


@pytest.mark.parametrize("cut", [0.5, 0.02])
def test_a_torn_image_message_is_one_line_and_dropped(rig: Rig, cut: float) -> None:
    """Bytes neither the raw read nor rclpy's decoder read: a warning, no output, no crash."""
    good = image_msg(render(*pose_for_features(0.1, 0.2)), stamp=5)
    assert not math.isnan(rig.send(good).point.x)
    data = serialize_message(good)
    before = len(rig.features)
    rig.pub_image.publish(data[:int(len(data) * cut)])  # torn: in the pixels, in the header
    assert rig.spin_until(lambda: any("unreadable Image" in w for w in rig.warnings))
    assert len(rig.features) == before  # no header to answer with: dropped
    line = [w for w in rig.warnings if "unreadable Image" in w]
    assert len(line) == 1 and "\n" not in line[0] and "/camera/image_raw" in line[0], line
    assert not math.isnan(rig.send(image_msg(render(*pose_for_features(0.1, 0.2)),
                                             stamp=6)).point.x)


def test_warnings_are_rate_limited(rig: Rig) -> None:
    msg, _ = bad_frames()["unsupported encoding"]
    for _ in range(4):
        assert_no_line(rig.send(msg))
    assert sum("unsupported encoding" in w for w in rig.warnings) == 1
    msg, _ = bad_frames()["short data"]
    assert_no_line(rig.send(msg))  # another kind of problem is reported at once
    assert any("data length" in w for w in rig.warnings)


def test_missing_camera_info(rig: Rig) -> None:
    frame = render(*pose_for_features(0.2, 0.3))
    # The first image is held for a CameraInfo that may be just behind it ...
    rig.send(image_msg(frame, stamp=1), info=None, expect=False)
    # ... a second one without CameraInfo releases it as "no line", with a warning.
    out = rig.send(image_msg(frame, stamp=2), info=None)
    assert out.header.stamp.sec == 1
    assert_no_line(out)
    assert any("CameraInfo" in w for w in rig.warnings)
    # The first CameraInfo processes the held frame.
    before = len(rig.features)
    rig.pub_info.publish(camera_info())
    assert rig.spin_until(lambda: len(rig.features) > before)
    assert rig.features[-1].header.stamp.sec == 2 and not math.isnan(rig.features[-1].point.x)


def test_camera_info_held_frame_is_processed_when_info_follows(rig: Rig) -> None:
    frame = image_msg(render(*pose_for_features(0.2, 0.3)), stamp=4)
    rig.send(frame, info=None, expect=False)
    rig.pub_info.publish(camera_info())
    assert rig.spin_until(lambda: len(rig.features) == 1)
    assert rig.features[0].header.stamp.sec == 4
    assert abs(rig.features[0].point.x - 0.2) * PX_PER_UNIT < 0.5


@pytest.mark.parametrize("info, text", [
    (camera_info(k=(0.0,) * 9), "invalid CameraInfo"),
    (CameraInfo(width=640, height=480, k=[160.0, 0, 319.5, 0, 160.0, 239.5, 0, 0, 1],
                d=[0.1, 0.0, 0.0, 0.0],
                distortion_model="equidistant"), "unsupported distortion model"),
    (CameraInfo(width=640, height=480, k=[160.0, 0, 319.5, 0, 160.0, 239.5, 0, 0, 1], binning_x=2),
     "binning/roi is not supported"),
])
def test_invalid_camera_info_gives_no_line_and_a_warning(rig: Rig, info: CameraInfo,
                                                         text: str) -> None:
    rig.pub_info.publish(info)
    assert rig.spin_until(lambda: any(text in w for w in rig.warnings)), rig.warnings
    assert rig.node.intrinsics is None
    assert_no_line(rig.send(image_msg(render(*pose_for_features(0.2, 0.3))), info=None))
    out = rig.send(image_msg(render(*pose_for_features(0.2, 0.3)), stamp=2))  # a valid one again
    assert abs(out.point.x - 0.2) * PX_PER_UNIT < 0.5


# ------------------------------------------------------------------------------------- parameters
def set_params(node: Node, **values):
    return node.set_parameters([Parameter(k, value=v) for k, v in values.items()])


def test_parameter_validation_rejects_with_a_reason(rig: Rig) -> None:
    cases = {"polarity": "grey", "color_channel": "hue", "min_confidence": 1.5,
             "max_jump_theta": 0.0, "tape_width_px": 0.5, "detector_pipeline": "legacy",
             "image_qos_reliability": "best_effort", "image_qos_depth": 3}
    for name, value in cases.items():
        before = rig.node.get_parameter(name).value
        (result,) = set_params(rig.node, **{name: value})
        assert not result.successful and result.reason, name
        assert rig.node.get_parameter(name).value == before
    (result,) = set_params(rig.node, min_confidence="high")  # wrong type
    assert not result.successful


def test_valid_parameter_changes_take_effect_without_restart(rig: Rig) -> None:
    pose = pose_for_features(0.0, 0.0)  # vertical line at u = 319.5
    img = image_msg(render(*pose), stamp=1)
    assert not math.isnan(rig.send(img).point.x)
    assert all(r.successful for r in set_params(rig.node, roi_x=400))
    assert_no_line(rig.send(img))
    assert all(r.successful for r in set_params(rig.node, roi_x=0, min_confidence=1.0))
    assert_no_line(rig.send(img))   # (polarity is a prior of the floor pipeline: not a gate)
    assert all(r.successful for r in set_params(rig.node, min_confidence=0.5,
                                                forward_direction=math.pi))
    out = rig.send(img)
    assert angle_error(out.point.y, math.pi) < 0.01


def test_color_channel_parameter_selects_the_channel(rig: Rig) -> None:
    pose = pose_for_features(0.4, -0.6)
    look = dict(tape_color_rgb=(220.0, 140.0, 40.0), floor_color_rgb=(170.0, 170.0, 170.0))
    frame = image_msg(render(*pose, "default", encoding="bgr8", **look), "bgr8")
    assert all(r.successful for r in set_params(rig.node, color_channel="blue"))
    out = rig.send(frame)
    assert abs(out.point.x - 0.4) * PX_PER_UNIT < 0.5
    assert math.degrees(angle_error(out.point.y, -0.6)) < 0.1


def test_debug_image_is_off_by_default_and_switchable(rig: Rig) -> None:
    frame = render(*pose_for_features(0.1, 0.2))
    rig.send(image_msg(frame, stamp=2))
    assert rig.debug_sub.get_publisher_count() == 0
    assert all(r.successful for r in set_params(rig.node, publish_debug_image=True))
    assert rig.spin_until(lambda: rig.debug_sub.get_publisher_count() > 0, 2.0)
    rig.send(image_msg(frame, stamp=3))
    assert rig.spin_until(lambda: bool(rig.debug))
    assert [m.header.stamp.sec for m in rig.debug] == [3]  # nothing for the frame before
    dbg = rig.debug[-1]
    assert dbg.encoding == "bgr8" and (dbg.width, dbg.height, dbg.step) == (640, 480, 1920)
    assert dbg.header.stamp.sec == 3 and len(dbg.data) == 640 * 480 * 3


def test_best_effort_image_subscription(ros_module_context, monkeypatch) -> None:
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    r = Rig(ros_module_context,
            overrides=[Parameter("image_qos_reliability", value="best_effort")],
            image_reliability=ReliabilityPolicy.BEST_EFFORT)
    try:
        frame = image_msg(render(*pose_for_features(0.2, 0.3), encoding="rgb8"), "rgb8")
        for _ in range(2):
            out = r.send(frame)
            assert abs(out.point.x - 0.2) * PX_PER_UNIT < 0.5
        # 921.6 kB best-effort frames without the shared-memory profile: one hint, once.
        assert sum("without a Fast DDS profile" in w for w in r.warnings) == 1
    finally:
        r.close()


def test_a_wrong_camera_height_is_told_once_with_the_height_the_tape_implies(
        ros_module_context) -> None:
    # the paper camera is 1 m up; told 2.5 m, it finds the tape by the width search
    r = Rig(ros_module_context, overrides=[Parameter("camera_height", value=2.5)])
    try:
        for stamp in (1, 2, 3):
            frame = render(*pose_for_features(0.1 + 0.01 * stamp, 0.3))
            out = r.send(image_msg(frame, stamp=stamp))
            assert abs(out.point.x - (0.1 + 0.01 * stamp)) * PX_PER_UNIT < 0.5
        hints = [w for w in r.warnings if "looks about" in w]
        assert len(hints) == 1, r.warnings               # once per 30 s, not per frame
        implied = float(hints[0].split("looks about ")[1].split(" m")[0])
        # the hint gives the height to the centimetre
        assert implied == pytest.approx(1.0, abs=0.065) and "camera_height 2.5 m" in hints[0]
    finally:
        r.close()
    # the right height: no hint
    r = Rig(ros_module_context)
    try:
        r.send(image_msg(render(*pose_for_features(0.1, 0.3)), stamp=1))
        assert not [w for w in r.warnings if "looks about" in w]
    finally:
        r.close()


def test_the_floor_pipeline_publishes_where_the_tape_ends_with_the_frames_header(
        ros_module_context) -> None:
    r = Rig(ros_module_context, overrides=[Parameter("detector_pipeline", value="floor")])
    ends: list[Range] = []
    r.driver.create_subscription(Range, "/tape_end", ends.append, 10)
    try:
        frame = render(*pose_for_features(0.1, 0.0))
        out = r.send(image_msg(frame, stamp=3))
        assert r.spin_until(lambda: len(ends) == 1, 2.0)
        assert ends[0].header.stamp.sec == 3 and abs(out.point.x - 0.1) * PX_PER_UNIT < 1.0
        assert math.isinf(ends[0].range) and ends[0].max_range > 1.0   # runs on out of view
        ended = frame.copy()
        ended[:160] = np.median(frame[:160])   # the tape ends 80 px (0.5 m) ahead
        r.send(image_msg(ended, stamp=4))
        assert r.spin_until(lambda: len(ends) == 2, 2.0)
        assert ends[1].range == pytest.approx(0.5, abs=0.1)
        assert ends[1].max_range == pytest.approx(ends[1].range, abs=0.05)
    finally:
        r.close()


def test_curve_features_carry_the_frames_header_and_match_line_features(
        ros_module_context) -> None:
    from geometry_msgs.msg import TwistWithCovarianceStamped

    r = Rig(ros_module_context, overrides=[Parameter("curvature_enabled", value=True)])
    curves: list[TwistWithCovarianceStamped] = []
    r.driver.create_subscription(TwistWithCovarianceStamped, "/curve_features", curves.append,
                                 10)
    try:
        msg = image_msg(render(*pose_for_features(0.1, 0.2)), stamp=7)
        msg.header.stamp.nanosec = 123
        out = r.send(msg)
        assert r.spin_until(lambda: len(curves) == 1, 2.0)
        assert curves[0].header == msg.header == out.header
        lin = curves[0].twist.twist.linear
        assert (lin.x, lin.y) == pytest.approx((out.point.x, out.point.y), abs=0.05)
    finally:
        r.close()


def test_a_view_too_narrow_for_the_tape_is_logged_and_on_diagnostics(ros_module_context) -> None:
    # 0.10 m up, 55 deg down, a 35 deg lens: about 0.12 m of floor across for a 5 cm tape
    mount = dict(detector_pipeline="floor", ground_projection=True, camera_height=0.1,
                 camera_pitch=math.radians(55.0), tape_width_m=0.05)
    r = Rig(ros_module_context, overrides=[Parameter(k, value=v) for k, v in mount.items()])
    statuses: list[DiagnosticStatus] = []
    r.driver.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: statuses.extend(m.status), 10)
    try:
        narrow = camera_info(k=(1000.0, 0.0, 319.5, 0.0, 1000.0, 239.5, 0.0, 0.0, 1.0))
        r.send(image_msg(np.full((480, 640), 170, np.uint8), stamp=1), info=narrow)
        told = [w for w in r.warnings if "needs 3 widths" in w]
        assert len(told) == 1 and "0.050 m tape" in told[0] and "m of floor across" in told[0]
        assert r.spin_until(lambda: any(s.name.endswith("floor view") for s in statuses), 3.0)
        view = [s for s in statuses if s.name.endswith("floor view")][-1]
        assert view.level == DiagnosticStatus.WARN and "needs 3 widths" in view.message
    finally:
        r.close()


def test_paper_yaml_section_loads(ros_module_context) -> None:
    node = LineDetectorNode(context=ros_module_context,
                            cli_args=["--ros-args", "--params-file", str(PAPER_YAML)])
    try:
        assert node.get_name() == "line_detector"
        assert node.get_parameter("use_sim_time").value is True
        assert node.get_parameter("polarity").value == "auto"
        assert node.get_parameter("tape_width_m").value == 0.05
        assert node.get_parameter("tape_width_px").value == 0.0  # 0: from tape_width_m
        assert node.get_parameter("image_qos_reliability").value == "reliable"
        descriptor = node.describe_parameter("min_confidence")
        assert descriptor.description and descriptor.floating_point_range[0].to_value == 1.0
    finally:
        node.destroy_node()


def test_invalid_startup_parameter_is_a_clear_error(ros_module_context) -> None:
    with pytest.raises(Exception, match="image_qos_reliability"):
        LineDetectorNode(context=ros_module_context,
                         parameter_overrides=[Parameter("image_qos_reliability",
                                                        value="sometimes")])


def test_the_legacy_pipeline_at_startup_is_one_clear_error_naming_what_to_do(
        ros_module_context) -> None:
    with pytest.raises(Exception, match="detector_pipeline: legacy: the legacy detectors were "
                       "removed .*delete the line"):
        LineDetectorNode(context=ros_module_context,
                         parameter_overrides=[Parameter("detector_pipeline", value="legacy")])


# ------------------------------------------------------------------------------------- specs
def test_docs_table_is_generated_from_the_specs() -> None:
    text = (REPO / "docs" / "line_detector.md").read_text(encoding="utf-8")
    table = NODE_PARAMETERS.markdown_table()
    assert table in text, "regenerate the table in docs/line_detector.md:\n" + table


def test_paper_yaml_section_is_known_valid_and_typed_as_declared() -> None:
    section = node_parameters(load_parameter_file(PAPER_YAML), "line_detector",
                              declared=NODE_PARAMETERS)
    assert section.pop("use_sim_time") is True  # rclpy's own parameter
    values, settings = NODE_PARAMETERS.validate(section)
    assert settings == NODE_PARAMETERS.build()  # the paper's set-up is the default one
    assert not settings.retired   # the shipped file sets no retired parameter
    for name, value in section.items():
        # rclpy refuses an integer for a double parameter (write 8.0, not 8)
        assert type(value) is YAML_TYPES[NODE_PARAMETERS[name].type], (name, value)


def test_specs_build_the_detector_config() -> None:
    settings = LINE_DETECTOR_PARAMETERS.build({"roi_x": 10, "roi_height": 200, "tape_width_px": 12,
                                               "color_channel": "blue"})
    assert isinstance(settings, LineDetectorSettings)
    assert settings.detector.roi == (10, 0, 0, 200) and settings.detector.tape_width_px == 12.0
    assert settings.color_channel == "blue" and settings.image_qos_reliability == "reliable"
    with pytest.raises(ValueError, match="color_channel: must be one of"):
        LINE_DETECTOR_PARAMETERS.validate({"color_channel": "hue"})
    with pytest.raises(ValueError, match="tape_width_px must be 0"):
        LINE_DETECTOR_PARAMETERS.validate({"tape_width_px": 0.5})
    assert {s.name for s in LINE_DETECTOR_PARAMETERS if s.read_only} == {
        "image_qos_reliability", "image_qos_depth", "image_transport"}


def test_debug_image_follows_a_node_rename(ros_context) -> None:
    """``~/debug_image``: under ``-r __node:=front_detector`` it is /front_detector/debug_image."""
    r = Rig(ros_context, [Parameter("publish_debug_image", value=True)],
            cli_args=["--ros-args", "-r", "__node:=front_detector"])
    try:
        renamed = r.driver.create_subscription(Image, "/front_detector/debug_image",
                                               r.debug.append, 10)
        assert r.spin_until(lambda: renamed.get_publisher_count() == 1, 5.0)
        assert r.debug_sub.get_publisher_count() == 0  # nothing on the old name
        r.send(image_msg(render(*pose_for_features(0.0, 0.0)), stamp=2))
        assert r.spin_until(lambda: bool(r.debug))
        assert r.debug[-1].header.stamp.sec == 2
    finally:
        r.close()
