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
The fast field readers give what the generic CDR decoder gives, on a real bag and odd messages.

The real bag is one the whole system recorded (the experiment, one short case with images):
every message of every topic metrics and figures read goes through both readers, and
``load_run`` with the fast readers switched off gives the same run to the bit.
"""
from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.decoder import DecoderFactory

from visionpf_ros.experiment import run as experiment
from visionpf_ros.experiment.bagdata import TOPICS, load_run
from visionpf_ros.recording import cdr_fields
from visionpf_ros.recording.bag_reader import (find_mcap, read_bag, read_bag_fields,
                                               read_bag_raw)


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cdr") / "run"
    capture = pytest.MonkeyPatch()
    capture.setattr(sys, "stdout", io.StringIO())
    stderr = io.StringIO()
    capture.setattr(sys, "stderr", stderr)
    try:
        code = experiment.main(["--duration", "1.5", "--cases", "exact", "--output", str(out),
                                "--seed", "3", "--no-progress"])
    finally:
        capture.undo()
    assert code == 0, stderr.getvalue()[-3000:]
    return out / "bags" / "exact"


def _generic_decoders(bag: Path) -> dict[str, object]:
    from mcap.reader import make_reader

    factory = DecoderFactory()
    with open(find_mcap(bag), "rb") as f:
        summary = make_reader(f).get_summary()
    return {c.topic: factory.decoder_for(c.message_encoding, summary.schemas[c.schema_id])
            for c in summary.channels.values()}


def test_every_recorded_message_reads_the_same_both_ways(bag: Path) -> None:
    wanted = ["/" + t for t in TOPICS]
    decoders = _generic_decoders(bag)
    seen: dict[str, int] = {}
    for item in read_bag_raw(bag, wanted):
        reader = cdr_fields.READERS[item.type_name]
        fast = reader.fast(item.data)
        generic = reader.generic(decoders[item.topic](item.data))
        assert fast == generic, item.topic
        assert [type(v) for v in fast] == [type(v) for v in generic], item.topic
        seen[item.topic] = seen.get(item.topic, 0) + 1
    assert set(seen) == set(wanted)  # every topic the metrics use was recorded and compared
    assert seen["/controller/state"] >= 100


def test_load_run_is_the_same_without_the_fast_readers(bag: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    fast = load_run(bag)

    def not_readable(_data: object) -> tuple:
        raise cdr_fields.NotReadable("switched off")

    for name, reader in cdr_fields.READERS.items():
        monkeypatch.setitem(cdr_fields.READERS, name, reader._replace(fast=not_readable))
    generic = load_run(bag)
    assert len(fast.state) > 100 and len(fast.pose) > 50 and len(fast.torques) > 100
    for part in ("pose", "true_features", "state", "torques", "path_error", "features"):
        a, b = getattr(fast, part), getattr(generic, part)
        assert np.array_equal(a.t, b.t), part
        assert list(a.values) == list(b.values), part
        for column in a.values:
            assert np.array_equal(a[column], b[column], equal_nan=True), (part, column)
    assert fast.t0_ns == generic.t0_ns
    assert (fast.metadata, fast.name) == (generic.metadata, generic.name)


def _serialize(msg: object) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(msg)


@pytest.mark.parametrize("frame", ["", "a", "odom", "world12", "base_link_x"])
def test_every_alignment_of_the_header(frame: str) -> None:
    from geometry_msgs.msg import PointStamped, PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    factory = DecoderFactory()
    point = PointStamped()
    point.header.frame_id = frame
    point.header.stamp.sec, point.header.stamp.nanosec = 12, 345
    point.point.x, point.point.y, point.point.z = 1.5, -2.25, 1e-300
    pose = PoseStamped()
    pose.header.frame_id = frame
    pose.pose.position.x, pose.pose.orientation.z, pose.pose.orientation.w = 3.0, 0.6, 0.8
    state = JointState()
    state.header.frame_id = frame
    state.name = [frame + "x" * k for k in range(5)] + ["été"]
    state.position = [float(k) / 3 for k in range(6)]
    state.velocity = [1.0]
    torques = Float64MultiArray()
    torques.layout.dim = [MultiArrayDimension(label=frame, size=2, stride=2)]
    torques.data = [0.1, -0.2]
    empty = Float64MultiArray()
    odom = _odometry(frame)
    for schema_id, msg in enumerate((point, pose, state, JointState(), torques, empty, odom), 1):
        type_name = f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"
        data = _serialize(msg)
        reader = cdr_fields.READERS[type_name]
        schema = _schema(type_name, schema_id)  # the factory caches decoders by schema id
        generic = reader.generic(factory.decoder_for("cdr", schema)(data))
        assert reader.fast(data) == generic, type_name


def _odometry(frame: str) -> object:
    from nav_msgs.msg import Odometry

    odom = Odometry(child_frame_id=frame[::-1] + "_c")
    odom.header.frame_id = frame
    odom.header.stamp.sec, odom.header.stamp.nanosec = 7, 999_999_999
    pose, twist = odom.pose.pose, odom.twist.twist
    pose.position.x, pose.position.y, pose.position.z = -1.25, 2.5, 1e-300
    pose.orientation.x, pose.orientation.z, pose.orientation.w = 0.1, 0.6, 0.8
    odom.pose.covariance[0] = odom.twist.covariance[35] = 9.0
    twist.linear.x, twist.linear.y, twist.angular.z = 0.5, -0.0, -0.75
    twist.linear.z = twist.angular.x = twist.angular.y = float("inf")
    return odom


def test_a_node_reads_what_rclpy_decodes(ros_context) -> None:
    """``messages.subscribe_fields``: a raw take read fast, the fields of the typed take."""
    from nav_msgs.msg import Odometry
    from rclpy.node import Node

    from _polling import poll
    from visionpf_ros.nodes.messages import subscribe_fields
    from visionpf_ros.nodes.runner import make_executor

    node = Node("fields", context=ros_context)
    publisher = node.create_publisher(Odometry, "fields_odom", 10)
    fast, typed = [], []
    subscribe_fields(node, Odometry, "fields_odom", fast.append, 10)
    node.create_subscription(Odometry, "fields_odom", typed.append, 10)
    executor = make_executor("events", ros_context)
    executor.add_node(node)
    try:
        assert poll(lambda: publisher.get_subscription_count() == 2, 10.0, spin=executor)
        sent = [_odometry(frame) for frame in ("odom", "", "a_much_longer_frame")]
        for msg in sent:
            publisher.publish(msg)
        assert poll(lambda: len(fast) == len(typed) == len(sent), 10.0, spin=executor)
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    assert fast == [cdr_fields.odometry_generic(msg) for msg in typed]
    assert [f.child_frame_id for f in fast] == ["modo_c", "_c", "emarf_regnol_hcum_a_c"]
    assert all(type(f) is cdr_fields.OdometryFields for f in fast)


def _schema(type_name: str, schema_id: int) -> object:
    from mcap.records import Schema
    from visionpf_ros.recording.msgdefs import message_definition

    return Schema(id=schema_id, name=type_name, encoding="ros2msg",
                  data=message_definition(type_name).encode())


def test_what_the_fast_reader_cannot_read_goes_to_the_generic_decoder() -> None:
    calls = []

    def decode(data: bytes) -> object:
        calls.append(data)
        raise ValueError("torn message")

    # big-endian encapsulation: not read fast, handed on
    with pytest.raises(ValueError, match="torn message"):
        cdr_fields.fields("geometry_msgs/msg/PointStamped", b"\x00\x00\x00\x00" + bytes(40),
                          decode)
    # torn: too short for its header; the generic decoder's error is what the caller sees
    with pytest.raises(ValueError, match="torn message"):
        cdr_fields.fields("sensor_msgs/msg/JointState", b"\x00\x01\x00\x00\x01", decode)
    assert len(calls) == 2


def test_a_topic_of_another_type_is_named(bag: Path) -> None:
    with pytest.raises(ValueError, match="/tape_end.*sensor_msgs/msg/Range"):
        next(iter(read_bag_fields(bag, ["/tape_end"])))
    assert next(iter(read_bag(bag, ["/tape_end"]))).msg.max_range >= 0.0


@pytest.mark.parametrize("fraction", [0.05, 0.3, 0.6, 0.97])
def test_a_truncated_or_damaged_bag_reads_as_a_prefix(bag: Path, tmp_path: Path,
                                                      fraction: float) -> None:
    """Cut the recorded file, or flip a byte there: what reads is the start of the run."""
    small = _rechunked(find_mcap(bag), tmp_path / "small_chunks.mcap")
    whole = load_run(small)
    assert len(whole.state) == len(load_run(bag).state)
    data = small.read_bytes()
    cut = int(len(data) * fraction)
    flip = _first_chunk_records(data, cut)
    for name, damaged in (("cut", data[:cut]),
                          ("flipped", data[:flip] + bytes([data[flip] ^ 0xFF]) + data[flip + 1:])):
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(damaged)
        part = load_run(path)
        for series in ("pose", "state", "torques"):
            a, b = getattr(whole, series), getattr(part, series)
            assert len(b) <= len(a), (name, series)
            n = len(b)
            if n:  # times from the same t0 when the first messages survived
                assert np.array_equal(a.t[:n] - a.t[0], b.t - b.t[0]), (name, series)
                for column in a.values:
                    assert np.array_equal(a[column][:n], b[column], equal_nan=True)
        # as many as the mcap library's own stream reader reads before the damage
        assert len(part.state) == _library_count(path, "/controller/state"), name
        if 0.3 <= fraction < 0.9:
            assert 0 < len(part.state) < len(whole.state), name


def _first_chunk_records(data: bytes, start: int) -> int:
    """
    Return the offset of the compressed records of the first chunk at or after ``start``.

    ``start`` itself past the last chunk (in the summary).
    A byte flipped there breaks the chunk's zstd frame. One flipped anywhere may land where
    no stream reader looks (a chunk's message index, its time range), so nothing would be
    damaged (the recorder's layout varies from run to run: seen once, at 60 %).
    """
    offset = 8                                      # the magic
    while offset + 9 <= len(data):
        opcode = data[offset]
        length = int.from_bytes(data[offset + 1:offset + 9], "little")
        content = offset + 9
        if opcode == 0x06 and offset >= start:      # Chunk: 3 x u64, u32 crc, compression
            compression = int.from_bytes(data[content + 28:content + 32], "little")
            return content + 32 + compression + 8   # after the records' u64 length
        offset = content + length
    return start


def _library_count(path: Path, topic: str) -> int:
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    channels, count = {}, 0
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message) and channels.get(record.channel_id) == topic:
                    count += 1
        except Exception:  # noqa: BLE001 - the damage ends the readable part
            pass
    return count


def _rechunked(source: Path, target: Path) -> Path:
    """Copy a bag into 16 kB chunks (the recorder's 1 MB holds a whole short run)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with open(source, "rb") as f, open(target, "wb") as out:
        reader = make_reader(f)
        writer = Writer(out, chunk_size=16384, compression=CompressionType.ZSTD)
        writer.start()
        summary = reader.get_summary()
        schemas = {i: writer.register_schema(s.name, s.encoding, s.data)
                   for i, s in summary.schemas.items()}
        channels = {i: writer.register_channel(c.topic, c.message_encoding,
                                               schemas[c.schema_id], dict(c.metadata))
                    for i, c in summary.channels.items()}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        writer.finish()
    return target


@pytest.mark.parametrize("frame", ["", "a", "cam", "camera", "camera_optical"])
@pytest.mark.parametrize("text", ["", "a", "rgb8", "mono16", "plumb_bob"])
def test_the_cameras_messages_read_the_same_both_ways_at_every_alignment(frame: str,
                                                                         text: str) -> None:
    """Image and CameraInfo: fast == generic, every offset the two strings give; torn: not."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CameraInfo, Image

    image = Image(height=2, width=3, encoding=text, is_bigendian=1, step=9,
                  data=bytes(range(18)))
    image.header.frame_id, image.header.stamp.sec, image.header.stamp.nanosec = frame, 7, 9
    data = _serialize(image)
    fast = cdr_fields.image(data)
    generic = cdr_fields.image_generic(deserialize_message(data, Image))
    assert fast[:-1] == generic[:-1] == (7, 9, frame, 2, 3, text, True, 9)
    assert bytes(fast.data) == bytes(generic.data) == bytes(range(18))
    info = CameraInfo(height=480, width=640, distortion_model=text,
                      d=[0.1, -0.2, 0.0, 1e-3, 0.5][:len(text)], binning_x=1, binning_y=2)
    info.header.frame_id = frame
    info.k = [500.0, 0.0, 320.5, 0.0, 501.0, 240.25, 0.0, 0.0, 1.0]
    info.roi.height, info.roi.width, info.roi.x_offset = 3, 4, 5
    data = _serialize(info)
    fast = cdr_fields.camera_info(data)
    assert fast == cdr_fields.camera_info_generic(deserialize_message(data, CameraInfo))
    assert fast[:2] == (640, 480) and fast[5:] == (1, 2, 4, 3) and fast[2][2] == 320.5
    for reader, whole in ((cdr_fields.image, _serialize(image)), (cdr_fields.camera_info, data)):
        with pytest.raises(cdr_fields.NotReadable):
            reader(whole[:len(whole) - 5])  # torn
        with pytest.raises(cdr_fields.NotReadable):
            reader(b"\x00\x00" + whole[2:])  # big endian
