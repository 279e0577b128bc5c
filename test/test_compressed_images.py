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
sensor_msgs/CompressedImage in and out: the codec, the recorder's CDR conversion, the detector.

The codec's png is lossless for every 8-bit encoding; the recorder's hand-written CDR decodes
with rclpy's own deserializer (frame_id lengths that move every alignment); the line_detector
with ``image_transport: compressed`` gives the same features from a png frame as from the raw
one, and one clear warning (no line) for a payload that does not decode.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from _detector_helpers import pose_for_features, render
from conftest import make_executor, spin_until
from visionpf_ros.core.vision import image_codec
from visionpf_ros.core.vision.detector_input import CameraInput, FrameInput
from visionpf_ros.core.vision.feature_pipeline import NODE_PARAMETERS, FeaturePipeline
from visionpf_ros.nodes.line_detector import LineDetectorNode
from visionpf_ros.nodes.messages import compressed_image_msg
from visionpf_ros.recording import image_compression


def _frame(encoding: str, width: int = 64, height: int = 48, seed: int = 3) -> np.ndarray:
    channels = 1 if encoding == "mono8" else (4 if encoding.endswith("a8") else 3)
    shape = (height, width) if channels == 1 else (height, width, channels)
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


# ---------------------------------------------------------------------------------- the codec
@pytest.mark.parametrize("encoding, stored", [("mono8", "mono8"), ("bgr8", "bgr8"),
                                              ("rgb8", "bgr8")])
def test_png_round_trip_is_lossless_and_names_the_encodings(encoding: str, stored: str) -> None:
    pixels = _frame(encoding)
    step = pixels.shape[1] * (1 if pixels.ndim == 2 else 3)
    fmt, data = image_codec.encode(pixels.tobytes(), 64, 48, step, encoding, "png")
    assert fmt == f"{encoding}; png compressed {stored}"  # compressed_image_transport's string
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    back = image_codec.decode(fmt, data)
    assert (back.width, back.height, back.step, back.encoding) == (64, 48, step, encoding)
    assert back.data == pixels.tobytes()


def test_padded_rows_and_alpha_are_dropped_on_the_way_in() -> None:
    pixels = _frame("mono8")
    padded = np.hstack((pixels, np.full((48, 16), 7, np.uint8)))
    fmt, data = image_codec.encode(padded.tobytes(), 64, 48, 80, "mono8")
    assert image_codec.decode(fmt, data).data == pixels.tobytes()
    rgba = _frame("rgba8")
    fmt, data = image_codec.encode(rgba.tobytes(), 64, 48, 256, "rgba8")
    back = image_codec.decode(fmt, data)
    assert back.encoding == "rgb8" and back.data == rgba[..., :3].tobytes()


def test_jpeg_is_close_and_bare_formats_decode() -> None:
    pixels = render(*pose_for_features(0.2, 0.3), "default")
    fmt, data = image_codec.encode(pixels.tobytes(), 640, 480, 640, "mono8", "jpeg")
    assert fmt == "mono8; jpeg compressed mono8" and len(data) < pixels.size / 2
    back = np.frombuffer(image_codec.decode(fmt, data).data, np.uint8).reshape(480, 640)
    assert np.abs(back.astype(int) - pixels).mean() < 3.0
    bare = image_codec.decode("jpeg", data)  # Foxglove's spelling: no encoding to restore
    assert bare.encoding == "mono8" and bare.data == back.tobytes()


@pytest.mark.parametrize("fmt, data, text", [
    ("png", b"", "does not decode"),
    ("png", b"\x89PNG not really", "does not decode"),
    ("mono8; tiff compressed mono8", b"xx", "unsupported CompressedImage format"),
])
def test_bad_payloads_say_what_is_wrong(fmt: str, data: bytes, text: str) -> None:
    with pytest.raises(image_codec.ImageCodecError, match=text):
        image_codec.decode(fmt, data)


def test_encode_refuses_what_it_cannot_compress() -> None:
    with pytest.raises(image_codec.ImageCodecError, match="cannot compress encoding 'mono16'"):
        image_codec.encode(b"\0" * 32, 4, 4, 8, "mono16")
    with pytest.raises(image_codec.ImageCodecError, match="malformed mono8 image"):
        image_codec.encode(b"\0" * 15, 4, 4, 4, "mono8")
    with pytest.raises(image_codec.ImageCodecError, match="unknown compressed format 'gif'"):
        image_codec.encode(b"\0" * 16, 4, 4, 4, "mono8", "gif")


# ------------------------------------------------------------------ the recorder's conversion
@pytest.mark.parametrize("frame_id", ["", "c", "cam", "cam0", "camera_optical_frame"])
@pytest.mark.parametrize("encoding", ["mono8", "rgb8"])
def test_recorder_cdr_conversion_decodes_with_rclpy(frame_id: str, encoding: str) -> None:
    pixels = _frame(encoding, 33, 7)  # odd sizes: no alignment comes for free
    step = 33 * (1 if encoding == "mono8" else 3)
    image = Image(height=7, width=33, encoding=encoding, step=step, data=pixels.tobytes())
    image.header.stamp.sec, image.header.stamp.nanosec = -5, 123456789
    image.header.frame_id = frame_id
    cdr = image_compression.compress_image_cdr(serialize_message(image))
    out = deserialize_message(cdr, CompressedImage)
    assert out.header == image.header
    stored = "mono8" if encoding == "mono8" else "bgr8"
    assert out.format == f"{encoding}; png compressed {stored}"
    assert image_codec.decode(out.format, bytes(out.data)).data == pixels.tobytes()


def test_recorder_maps_raw_images_to_their_compressed_topic() -> None:
    assert image_compression.recorded_as("/camera/image_raw", "sensor_msgs/msg/Image", "png") \
        == ("/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage")
    assert image_compression.recorded_as("/camera/image_raw", "sensor_msgs/msg/Image", "raw") \
        == ("/camera/image_raw", "sensor_msgs/msg/Image")
    assert image_compression.recorded_as("/odom", "nav_msgs/msg/Odometry", "png") == \
        ("/odom", "nav_msgs/msg/Odometry")
    assert image_compression.converter("nav_msgs/msg/Odometry", "png") is None
    with pytest.raises(ValueError, match="truncated"):
        image_compression.compress_image_cdr(serialize_message(Image())[:12])


# ------------------------------------------------------------------------------ the detector
class CompressedRig:
    """A line_detector taking image_transport compressed, and a driver publishing to it."""

    def __init__(self, context) -> None:
        self.node = LineDetectorNode(context=context, parameter_overrides=[
            Parameter("image_transport", value="compressed")])
        self.warnings: list[str] = []
        real_warning = self.node.get_logger().warning
        self.node.get_logger().warning = \
            lambda message, **kw: (self.warnings.append(message), real_warning(message, **kw))
        self.driver = Node("compressed_test_driver", context=context)
        self.pub_image = self.driver.create_publisher(
            CompressedImage, "/camera/image_raw/compressed", QoSProfile(depth=5))
        self.pub_info = self.driver.create_publisher(CameraInfo, "/camera/camera_info", 5)
        self.features: list[PointStamped] = []
        self.driver.create_subscription(PointStamped, "/line_features", self.features.append, 10)
        self.executor = make_executor(context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.driver)
        assert spin_until(self.executor, lambda: self.pub_image.get_subscription_count() > 0
                          and self.pub_info.get_subscription_count() > 0, 5.0)

    def send(self, msg: CompressedImage) -> PointStamped:
        before = len(self.features)
        info = CameraInfo(width=640, height=480, d=[0.0] * 5, distortion_model="plumb_bob",
                          k=[160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0])
        info.header = msg.header
        self.pub_info.publish(info)
        assert spin_until(self.executor, lambda: self.node.intrinsics is not None, 2.0)
        self.pub_image.publish(msg)
        assert spin_until(self.executor, lambda: len(self.features) > before, 5.0), \
            "no /line_features for a compressed frame"
        return self.features[-1]

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.driver.destroy_node()


@pytest.fixture
def compressed_rig(ros_module_context):
    rig = CompressedRig(ros_module_context)
    yield rig
    rig.close()


def test_detector_gives_the_raw_frames_features_from_a_png_frame(compressed_rig) -> None:
    pixels = render(*pose_for_features(0.3, 0.4), "moderate")
    header = Image().header
    header.stamp.sec, header.frame_id = 7, "camera_optical_frame"
    out = compressed_rig.send(compressed_image_msg(header, pixels.tobytes(), 640, 480, 640,
                                                   "mono8", "png"))
    assert out.header.stamp.sec == 7 and out.header.frame_id == "camera_optical_frame"
    assert out.point.z > 0.5 and not math.isnan(out.point.x)
    # the raw frame through a fresh pipeline of the same parameters: the very same numbers
    pipeline = FeaturePipeline(NODE_PARAMETERS.build())
    camera = CameraInput(pipeline, "camera/camera_info")
    camera.update((640, 480, (160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0),
                   (0.0,) * 5, "plumb_bob", 0, 0, 0, 0))
    frame = FrameInput(pipeline, camera, "camera/image_raw", {}).measure(
        pixels.tobytes(), 640, 480, 640, "mono8", False, 7.0)
    assert (out.point.x, out.point.y, out.point.z) == \
        (frame.line.rho, frame.line.theta, frame.line.confidence)
    assert not compressed_rig.warnings


def test_detector_says_in_one_line_why_a_payload_does_not_decode(compressed_rig) -> None:
    msg = CompressedImage(format="png", data=b"\x89PNG broken")
    msg.header.stamp.sec = 3
    out = compressed_rig.send(msg)
    assert math.isnan(out.point.x) and out.point.z == 0.0  # no line, and the node lives on
    assert any("does not decode" in w for w in compressed_rig.warnings), compressed_rig.warnings


# --------------------------------------------------------------------------- the closed loop
def test_the_loop_closes_on_a_compressed_camera_and_the_bag_keeps_it(tmp_path) -> None:
    """sim_node and line_detector both on image_transport compressed (png), lockstep."""
    from visionpf_ros.bringup import params as paramfile
    from visionpf_ros.bringup.domains import claim_ros_domain
    from visionpf_ros.bringup.system import InProcessSystem, default_params_file
    from visionpf_ros.recording import read_bag
    from visionpf_ros import topics

    bag_dir = tmp_path / "bag"
    overlay = paramfile.write_parameter_file(tmp_path / "overlay.yaml", paramfile.merge_trees({}, {
        "sim_node": {"timing_mode": "lockstep", "duration": 0.5, "image_transport": "compressed"},
        "line_detector": {"image_transport": "compressed"},
        "recorder": {"bag_dir": str(bag_dir),
                     "topics": [topics.IMAGE_COMPRESSED, topics.LINE_FEATURES, topics.ODOM]},
    }))
    domain, lock = claim_ros_domain()
    with lock, InProcessSystem([default_params_file(), overlay], log_level="warn",
                               domain_id=domain) as system:
        sim = system.nodes["sim_node"]
        assert system.spin_until(lambda: sim.finished, timeout=60.0), "the lockstep stalled"
        assert sim.torque_messages >= 45
        system.spin_until(lambda: False, timeout=0.3)  # the last messages reach the bag
    frames = [m.msg for m in read_bag(bag_dir, topics=["/camera/image_raw/compressed"])]
    features = [m.msg for m in read_bag(bag_dir, topics=["/line_features"])]
    assert len(frames) >= 5 and len(features) == len(frames)
    assert {f.format for f in frames} == {"mono8; png compressed mono8"}  # stored as it came
    assert all(f.point.z > 0.5 for f in features)  # the line was found in every frame

    def stamps(msgs):
        return [(m.header.stamp.sec, m.header.stamp.nanosec) for m in msgs]
    assert stamps(features) == stamps(frames)


def test_a_remapped_camera_is_taken_on_its_own_compressed_topic(ros_module_context) -> None:
    """image_transport's rule: the compressed stream is the (remapped) raw topic + /compressed."""
    node = LineDetectorNode(context=ros_module_context, cli_args=[
        "--ros-args", "-r", "camera/image_raw:=/cam/image_raw"],
        parameter_overrides=[Parameter("image_transport", value="compressed")])
    try:
        subscribed = {name: types for name, types in
                      node.get_subscriber_names_and_types_by_node(node.get_name(), "/")}
        assert subscribed.get("/cam/image_raw/compressed") == ["sensor_msgs/msg/CompressedImage"]
        assert "/camera/image_raw" not in subscribed
    finally:
        node.destroy_node()
