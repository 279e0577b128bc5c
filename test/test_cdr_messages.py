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

"""The nodes' serialized outputs decode to the messages ``nodes.messages`` builds, bit for bit."""
import math
import struct

from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import Image, JointState, Range
from std_msgs.msg import Float64MultiArray, Header

from visionpf_ros.core.control.supervisor import STATE_NAMES
from visionpf_ros.core.vision.features import Features
from visionpf_ros.nodes import cdr_messages, messages


def bits(values) -> bytes:
    """Pack floats into their bytes: NaN equals NaN, -0.0 differs from 0.0."""
    values = list(values)
    return struct.pack(f"<{len(values)}d", *values)


def header(frame_id: str = "camera_optical") -> Header:
    return Header(stamp=Time(sec=1234, nanosec=567_890_123), frame_id=frame_id)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 8, 31])
def test_tape_path_bytes_decode_to_the_built_path(n):
    rng = np.random.default_rng(n)
    poses = rng.normal(size=(n, 3)) * (1.0, 1.0, 3.0)
    h = header()
    built = messages.tape_path_msg(h, poses)
    data = cdr_messages.tape_path_cdr(h.stamp, poses)
    decoded = deserialize_message(data, Path)
    assert decoded.header == built.header and len(decoded.poses) == n
    for got, want in zip(decoded.poses, built.poses):
        assert got.header == want.header
        p, q = got.pose, want.pose
        assert bits([p.position.x, p.position.y, p.position.z, p.orientation.x,
                     p.orientation.y, p.orientation.z, p.orientation.w]) == bits(
            [q.position.x, q.position.y, q.position.z, q.orientation.x, q.orientation.y,
             q.orientation.z, q.orientation.w])


@pytest.mark.parametrize("n", [0, 1, 5])
def test_tape_path_read_from_rclpy_bytes_as_tape_path_of(n):
    poses = np.column_stack([np.linspace(0.1, 0.5, n), np.linspace(-0.02, 0.03, n),
                             np.linspace(-3.0, 3.1, n)])
    msg = messages.tape_path_msg(header(), poses)
    sec, nanosec, read = cdr_messages.tape_path_of_cdr(serialize_message(msg))
    assert (sec, nanosec) == (1234, 567_890_123)
    want = messages.tape_path_of(msg)
    assert read.shape == want.shape == (n, 3) and read.tobytes() == want.tobytes()


def test_tape_path_reader_leaves_what_it_cannot_read_to_rclpy():
    data = serialize_message(messages.tape_path_msg(header(), np.ones((3, 3))))
    assert cdr_messages.tape_path_of_cdr(data[:-20]) is None  # torn
    assert cdr_messages.tape_path_of_cdr(b"\x00\x00" + data[2:]) is None  # big endian


@pytest.mark.parametrize("torques", [(0.0, 0.0), (1.25, -0.5), (-0.0, 3e-300)])
def test_torques_bytes_decode_to_torques_msg(torques):
    decoded = deserialize_message(cdr_messages.torques_cdr(*torques), Float64MultiArray)
    built = messages.torques_msg(torques)
    assert decoded.layout == built.layout and bits(decoded.data) == bits(built.data)


def test_state_bytes_decode_to_state_msg_with_nan_for_the_absent():
    values = {name: 0.1 * i - 1.0 for i, name in enumerate(STATE_NAMES) if i % 3}
    values["active"] = True  # flags may come as bools: float() as state_msg does
    state = cdr_messages.StateCdr(STATE_NAMES)
    decoded = deserialize_message(state.serialize(7, 8, values), JointState)
    built = messages.state_msg(Time(sec=7, nanosec=8), STATE_NAMES, values)
    assert decoded.header == built.header and list(decoded.name) == list(built.name)
    assert bits(decoded.position) == bits(built.position)
    assert math.isnan(decoded.position[0])
    assert len(decoded.velocity) == len(decoded.effort) == 0


@pytest.mark.parametrize("frame_id", ["", "cam", "camera_optical_frame"])
@pytest.mark.parametrize("shape,encoding", [((6, 10, 3), "bgr8"), ((5, 7), "mono8")])
def test_image_bytes_decode_to_the_image(frame_id, shape, encoding):
    image = np.random.default_rng(0).integers(0, 256, size=shape, dtype=np.uint8)
    h = header(frame_id)
    decoded = deserialize_message(cdr_messages.image_cdr(h, image, encoding), Image)
    built = Image(header=h, height=shape[0], width=shape[1], encoding=encoding,
                  step=image.strides[0], data=image.tobytes())
    assert decoded == built
    view = image[:, ::2]  # not contiguous: copied, rows unpadded
    decoded = deserialize_message(cdr_messages.image_cdr(h, view, encoding), Image)
    assert decoded.width == view.shape[1] and bytes(decoded.data) == view.tobytes()


def test_markers_bytes_decode_to_the_markers_marker_msg_builds():
    from visualization_msgs.msg import MarkerArray

    from visionpf_ros.core.viz.scene import ARROW, LINE_STRIP, Shape

    stamp = Time(sec=12, nanosec=345)
    trace = [(0.1 * i, -0.05 * i, 0.01) for i in range(40)]
    shapes = [Shape("detected_line", LINE_STRIP, ((0.0, 0.0, 0.0), (1.0, 0.5, 0.0)),
                    (1.0, 0.2, 0.1, 0.9), 0.02),
              Shape("approach", ARROW, ((0.0, 0.0, 0.0), (0.3, 0.1, 0.0)),
                    (0.3, 0.6, 0.9, 1.0), 0.015),
              Shape("predicted_line", LINE_STRIP, (), (0.5, 0.5, 0.5, 1.0), 0.01),  # DELETE
              Shape("trace", LINE_STRIP, tuple(trace), (0.0, 1.0, 0.0, 0.7), 0.01)]
    points = {"trace": [cdr_messages.point_cdr(p) for p in trace]}
    for frame_id in ("odom", "world", ""):
        for n in range(len(shapes) + 1):  # every alignment the markers can start at
            chosen = shapes[:n] + shapes[:n][::-1]
            data = cdr_messages.marker_array_cdr([(s, points.get(s.ns)) for s in chosen],
                                                 frame_id, stamp)
            built = MarkerArray(markers=[messages.marker_msg(s, frame_id, stamp)
                                         for s in chosen])
            # as a subscriber gets it (the colours are float32)
            want = deserialize_message(serialize_message(built), MarkerArray)
            assert deserialize_message(data, MarkerArray) == want


@pytest.mark.parametrize("frame_id", ["", "c", "cam", "camera_optical", "abcdefg"])
@pytest.mark.parametrize("values", [(0.1, -0.2, 0.75), (math.nan, math.nan, 0.0),
                                    (-0.0, 3e-300, 1.0)])
def test_line_features_bytes_decode_to_line_features_msg(frame_id, values):
    h = header(frame_id)
    decoded = deserialize_message(cdr_messages.line_features_cdr(h, *values), PointStamped)
    built = messages.line_features_msg(h, Features(*values))
    assert decoded.header == built.header
    assert bits([decoded.point.x, decoded.point.y, decoded.point.z]) == bits(
        [built.point.x, built.point.y, built.point.z])


@pytest.mark.parametrize("frame_id", ["", "c", "cam", "camera_optical", "abcdefg"])
@pytest.mark.parametrize("end", [(0.4, 0.9), (math.inf, 1.2), (math.nan, 0.0),
                                 (0.123456789, 1e-39)])
def test_tape_end_bytes_decode_to_tape_end_msg(frame_id, end):
    h = header(frame_id)
    decoded = deserialize_message(cdr_messages.tape_end_cdr(h, *end), Range)
    built = messages.tape_end_msg(h, *end)
    assert decoded.header == built.header and decoded.radiation_type == built.radiation_type
    fields = ("field_of_view", "min_range", "max_range", "range", "variance")
    assert struct.pack("<5f", *(getattr(decoded, f) for f in fields)) == struct.pack(
        "<5f", *(getattr(built, f) for f in fields))
