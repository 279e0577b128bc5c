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
Recorder round trip.

Real publishers -> RecorderNode in an executor -> bag -> independent readers.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64MultiArray

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _polling import poll  # noqa: E402
from conftest import spin_until  # noqa: E402

from visionpf_ros.core.vision import image_codec  # noqa: E402
from visionpf_ros.nodes.recorder import RecorderNode  # noqa: E402
from visionpf_ros.recording import (RUN_METADATA_NAME, load_metadata_file, read_bag,  # noqa: E402
                                    read_bag_raw, read_run_metadata, scan_bag)

N = 12  # messages per topic


def _stamp(i: int) -> Time:
    return Time(sec=100 + i, nanosec=1000 * i)


def make_messages() -> dict[str, tuple[type, list]]:
    rng = np.random.default_rng(7)
    images, odoms, points, torques, states, clocks = [], [], [], [], [], []
    for i in range(N):
        img = Image()
        img.header.stamp, img.header.frame_id = _stamp(i), "camera_optical_frame"
        img.height, img.width, img.encoding, img.step = 48, 64, "mono8", 64
        img.data = rng.integers(0, 256, 48 * 64, dtype=np.uint8).tobytes()
        images.append(img)
        odom = Odometry()
        odom.header.stamp, odom.header.frame_id = _stamp(i), "odom"
        odom.child_frame_id = "base_link"
        odom.pose.pose.position.x, odom.pose.pose.position.y = 0.1 * i, -2.0 + 0.01 * i
        odom.pose.covariance = [float(k) for k in range(36)]
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = 0.5, -0.25 * i
        odoms.append(odom)
        pt = PointStamped()
        pt.header.stamp = _stamp(i)
        lost = i % 4 == 3  # the "no line" encoding must survive the round trip
        pt.point.x, pt.point.y, pt.point.z = ((math.nan, math.nan, 0.0) if lost
                                              else (0.01 * i, -0.02 * i, 0.9))
        points.append(pt)
        torques.append(Float64MultiArray(data=[0.1 * i, -0.3 * i]))
        js = JointState()
        js.header.stamp = _stamp(i)
        js.name, js.position = ["e_rho", "e_theta", "u"], [0.5 * i, -1.5, 1e-9 * i]
        states.append(js)
        clocks.append(Clock(clock=Time(sec=i // 100, nanosec=(i % 100) * 10_000_000)))
    return {
        "/camera/image_raw": (Image, images),
        "/odom": (Odometry, odoms),
        "/line_features": (PointStamped, points),
        "/wheel_torques": (Float64MultiArray, torques),
        "/controller/state": (JointState, states),
        "/clock": (Clock, clocks),
    }


TYPE_NAMES = {
    "/camera/image_raw": "sensor_msgs/msg/Image",
    "/odom": "nav_msgs/msg/Odometry",
    "/line_features": "geometry_msgs/msg/PointStamped",
    "/wheel_torques": "std_msgs/msg/Float64MultiArray",
    "/controller/state": "sensor_msgs/msg/JointState",
    "/clock": "rosgraph_msgs/msg/Clock",
}
# what the bag holds: the raw image stored as image_transport's compressed stream (png default)
BAG_TYPES = {("/camera/image_raw/compressed" if t == "/camera/image_raw" else t):
             ("sensor_msgs/msg/CompressedImage" if t == "/camera/image_raw" else n)
             for t, n in TYPE_NAMES.items()}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, ros_module_context):
    """Publish every message with a real node, record with RecorderNode, close; yield the bag."""
    bag_dir = tmp_path_factory.mktemp("rec") / "roundtrip"
    context = ros_module_context
    executor = SingleThreadedExecutor(context=context)
    messages = make_messages()
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter("bag_dir", value=str(bag_dir)),
        # The default topic list plus a topic nobody publishes: it must simply stay empty.
        Parameter("topics", value=list(TYPE_NAMES) + ["/sim/ground_truth/pose"]),
        Parameter("compression", value="zstd"),
        Parameter("chunk_size", value=8192),  # several chunks
        Parameter("run_metadata_yaml",
                  value="controller:\n  ros__parameters:\n    k_delta: 1.0\n"),
        Parameter("seed", value=42),
    ])
    talker = rclpy.create_node("recorder_test_talker", context=context)
    publishers = {topic: talker.create_publisher(cls, topic, 100) for topic,
                  (cls, _) in messages.items()}
    executor.add_node(recorder)
    executor.add_node(talker)
    try:
        assert spin_until(executor,
                          lambda: all(p.get_subscription_count() >= 1
                                      for p in publishers.values()),
                          timeout=10.0), "recorder never subscribed"
        for i in range(N):
            for topic, (_, msgs) in messages.items():
                publishers[topic].publish(msgs[i])
            executor.spin_once(timeout_sec=0.0)
        total = N * len(messages)
        assert spin_until(executor, lambda: recorder.writer.messages_received >= total,
                          timeout=10.0), \
            f"only {recorder.writer.messages_received} of {total} messages reached the recorder"
        rejected = recorder.set_parameters([Parameter("compression", value="lz4")])[0]
        bad_topic = recorder.set_parameters([Parameter("topics",
                                                       value=["/ok", "not a topic!"])])[0]
        wrong_type = recorder.set_parameters([Parameter("topics", value=5)])[0]
        live = recorder.set_parameters([Parameter("flush_period", value=0.5)])[0]
        recorder.close()
        yield {"bag_dir": bag_dir, "messages": messages, "rejected": rejected,
               "bad_topic": bad_topic,
               "live": live, "wrong_type": wrong_type, "recorder": recorder}
    finally:
        executor.shutdown()
        recorder.destroy_node()
        talker.destroy_node()
        rclpy.try_shutdown(context=context)


def test_bag_layout_and_metadata_yaml(recorded):
    bag_dir: Path = recorded["bag_dir"]
    assert sorted(p.name for p in bag_dir.iterdir()) == ["metadata.yaml", "roundtrip_0.mcap"]
    info = load_metadata_file(bag_dir)
    assert info["version"] >= 5 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["roundtrip_0.mcap"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert counts == {topic: N for topic in BAG_TYPES}
    assert info["message_count"] == N * len(BAG_TYPES)
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert meta["type"] == BAG_TYPES[meta["name"]]
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"].startswith("RIHS01_")
        assert meta["offered_qos_profiles"]
        assert meta["offered_qos_profiles"][0]["reliability"] == "reliable"
    times = [m.log_time_ns for m in read_bag_raw(bag_dir)]
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert info["duration"]["nanoseconds"] == max(times) - min(times)
    assert info["files"][0]["message_count"] == info["message_count"]


def test_rosbags_reads_every_message(recorded):
    """The bag reads with rosbags (an independent rosbag2 implementation) via metadata.yaml."""
    messages = recorded["messages"]
    typestore = get_typestore(Stores.ROS2_JAZZY)
    seen: dict[str, list[bytes]] = {}
    with RosbagsReader(recorded["bag_dir"]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == BAG_TYPES
        for connection, _, raw in reader.messages():
            seen.setdefault(connection.topic, []).append(bytes(raw))
            typestore.deserialize_cdr(raw, connection.msgtype)  # decodes with its own type store
    # the image as the recorder compressed it: its CDR decodes with rosbags' own store too
    compressed = [typestore.deserialize_cdr(raw, "sensor_msgs/msg/CompressedImage")
                  for raw in seen.pop("/camera/image_raw/compressed")]
    assert [(m.header.stamp.sec, m.format) for m in compressed] == \
        [(100 + i, "mono8; png compressed mono8") for i in range(N)]
    for topic, (cls, msgs) in messages.items():
        if topic == "/camera/image_raw":
            continue  # compared pixel by pixel in test_mcap_reader_schemas_and_decoded_payloads
        # The recorder stores the CDR that came off the wire. It is not byte-equal to a local
        # serialize_message() (uninitialised alignment padding, trailing padding), so compare
        # decoded values; repr() makes NaN == NaN.
        assert [repr(deserialize_message(raw, cls)) for raw in seen[topic]] == \
            [repr(m) for m in msgs], topic


def test_mcap_reader_schemas_and_decoded_payloads(recorded):
    messages = recorded["messages"]
    mcap_path = recorded["bag_dir"] / "roundtrip_0.mcap"
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == N * len(BAG_TYPES)
        assert len(summary.chunk_indexes) > 1
        assert all(c.compression == "zstd" for c in summary.chunk_indexes)
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == set(BAG_TYPES.values())
        assert all(s.encoding == "ros2msg" for s in schemas.values())
        odom_def = schemas["nav_msgs/msg/Odometry"].data.decode()
        for dep in ("std_msgs/Header", "geometry_msgs/PoseWithCovariance", "geometry_msgs/Twist",
                    "builtin_interfaces/Time", "geometry_msgs/Vector3"):
            assert odom_def.count("=" * 80 + f"\nMSG: {dep}\n") == 1, dep
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert yaml.safe_load(channel.metadata["offered_qos_profiles"])
        decoded: dict[str, list] = {}
        for _, channel, _, msg in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append(msg)
    assert {t: len(v) for t, v in decoded.items()} == {t: N for t in BAG_TYPES}
    for i in range(N):
        img_in = messages["/camera/image_raw"][1][i]
        img_out = decoded["/camera/image_raw/compressed"][i]  # decoded by mcap_ros2, not by us
        assert (img_out.format, img_out.header.frame_id) == ("mono8; png compressed mono8",
                                                             "camera_optical_frame")
        assert (img_out.header.stamp.sec, img_out.header.stamp.nanosec) == (100 + i, 1000 * i)
        pixels = image_codec.decode(img_out.format, bytes(img_out.data))
        assert (pixels.height, pixels.width, pixels.encoding) == (48, 64, "mono8")
        assert pixels.data == bytes(img_in.data)  # png: lossless
        odom_in, odom_out = messages["/odom"][1][i], decoded["/odom"][i]
        assert odom_out.pose.pose.position.y == odom_in.pose.pose.position.y
        assert list(odom_out.pose.covariance) == list(odom_in.pose.covariance)
        assert odom_out.twist.twist.angular.z == odom_in.twist.twist.angular.z
        assert odom_out.child_frame_id == "base_link"
        assert decoded["/wheel_torques"][i].data == list(messages["/wheel_torques"][1][i].data)
        js_in, js_out = messages["/controller/state"][1][i], decoded["/controller/state"][i]
        assert list(js_out.name) == list(js_in.name)
        assert list(js_out.position) == list(js_in.position)
        assert decoded["/clock"][i].clock.nanosec == messages["/clock"][1][i].clock.nanosec


def test_package_reader_api(recorded):
    messages = recorded["messages"]
    got = list(read_bag(recorded["bag_dir"]))
    assert len(got) == N * len(BAG_TYPES)
    features = [m for m in got if m.topic == "/line_features"]
    assert [m.type_name for m in features] == ["geometry_msgs/msg/PointStamped"] * N
    for (topic, type_name, log_time_ns, msg), sent in zip(features, messages["/line_features"][1]):
        assert msg.header.stamp.sec == sent.header.stamp.sec
        for a, b in ((msg.point.x, sent.point.x), (msg.point.y, sent.point.y),
                     (msg.point.z, sent.point.z)):
            assert (math.isnan(a) and math.isnan(b)) or a == b
    only = list(read_bag(recorded["bag_dir"], topics=["/odom"]))
    assert len(only) == N and {m.topic for m in only} == {"/odom"}
    per_topic_times = [m.log_time_ns for m in got if m.topic == "/odom"]
    assert per_topic_times == sorted(per_topic_times)
    scan = scan_bag(recorded["bag_dir"])
    assert scan.complete and scan.counts == {t: N for t in BAG_TYPES}


def test_run_metadata_record(recorded):
    meta = read_run_metadata(recorded["bag_dir"])
    assert meta["seed"] == "42"
    assert yaml.safe_load(meta["parameters_yaml"]) == \
        {"controller": {"ros__parameters": {"k_delta": 1.0}}}
    assert meta["package_version"] and meta["git_revision"]
    assert len(meta["git_revision"]) == 40 or meta["git_revision"] == "unknown"
    own = yaml.safe_load(meta["recorder_parameters"])["recorder"]["ros__parameters"]
    assert own["chunk_size"] == 8192 and own["compression"] == "zstd"
    info = load_metadata_file(recorded["bag_dir"])
    assert info["custom_data"]["visionpf_ros.seed"] == "42"
    with open(recorded["bag_dir"] / "roundtrip_0.mcap", "rb") as f:
        names = [m.name for m in make_reader(f).iter_metadata()]
    assert RUN_METADATA_NAME in names and "rosbag2" in names


def test_parameter_validation(recorded):
    # start-only parameters are read-only: rclpy refuses them with the reason
    assert not recorded["rejected"].successful and "read-only" in recorded["rejected"].reason
    assert not recorded["bad_topic"].successful and "not a topic!" in recorded["bad_topic"].reason
    wrong_type = recorded["wrong_type"]
    assert not wrong_type.successful and "string_array" in wrong_type.reason
    assert recorded["live"].successful
    assert recorded["recorder"].writer.flush_period == 0.5
    described = recorded["recorder"].describe_parameters(["compression", "bag_dir",
                                                          "flush_period"])
    assert [d.read_only for d in described] == [True, True, False]


def test_invalid_compression_is_a_clear_error(tmp_path, ros_context):
    context = ros_context
    try:
        with pytest.raises(ValueError, match="compression"):
            RecorderNode(context=context, parameter_overrides=[
                Parameter("bag_dir", value=str(tmp_path / "x")),
                Parameter("compression", value="gzip")])
    finally:
        rclpy.try_shutdown(context=context)


def test_empty_topic_lists_on_the_command_line(tmp_path, ros_context):
    """``topics:=[]`` (no type in an empty list) is accepted and means: record nothing."""
    context = ros_context
    try:
        recorder = RecorderNode(context=context, cli_args=[
            "--ros-args", "-p", f"bag_dir:={tmp_path / 'empty'}", "-p", "topics:=[]",
            "-p", "exclude_topics:=[]"])
        recorder.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    own = yaml.safe_load(read_run_metadata(tmp_path / "empty")["recorder_parameters"])
    assert own["recorder"]["ros__parameters"]["topics"] == []
    assert own["recorder"]["ros__parameters"]["exclude_topics"] == []
    assert scan_bag(tmp_path / "empty").counts == {}


def test_paper_yaml_section_starts_the_recorder(tmp_path, ros_context):
    """Every value of the recorder section is accepted by rclpy (types as declared)."""
    from visionpf_ros import topics

    context = ros_context
    try:
        paper_yaml = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"
        recorder = RecorderNode(context=context, cli_args=[
            "--ros-args", "--params-file", str(paper_yaml),
            "-p", f"bag_dir:={tmp_path / 'paper'}"])
        assert recorder.get_parameter("use_sim_time").value is True
        recorder.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    own = yaml.safe_load(read_run_metadata(tmp_path / "paper")["recorder_parameters"])
    assert own["recorder"]["ros__parameters"]["topics"] == list(topics.RECORDED)


@pytest.mark.parametrize("executor_kind", ["single", "events"])
def test_all_topics_discovers_and_live_topic_changes(tmp_path, ros_context, executor_kind):
    """
    all_topics picks up a topic of unknown type from the graph; a live change drops it again.

    Also under rclpy's EventsExecutor, which the bring-up uses by default.
    """
    from rclpy.experimental.events_executor import EventsExecutor
    from std_msgs.msg import String

    context = ros_context
    executor_class = EventsExecutor if executor_kind == "events" else SingleThreadedExecutor
    executor = executor_class(context=context)
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter("bag_dir", value=str(tmp_path / "discovered")),
        Parameter("topics", Parameter.Type.STRING_ARRAY, []),
        Parameter("all_topics", value=True),
        Parameter("discovery_period", value=0.1),
    ])
    talker = rclpy.create_node("recorder_discovery_talker", context=context)
    pub = talker.create_publisher(String, "/recorder_test/discovered", 10)
    executor.add_node(recorder)
    executor.add_node(talker)
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() >= 1, timeout=10.0)
        for i in range(5):
            pub.publish(String(data=f"hello {i}"))
        assert spin_until(executor, lambda: recorder.writer.messages_received >= 5, timeout=10.0)
        result = recorder.set_parameters([Parameter("all_topics", value=False),
                                          Parameter("topics", value=["/odom"])])
        assert all(r.successful for r in result)
        assert spin_until(executor, lambda: pub.get_subscription_count() == 0, timeout=10.0)
        pub.publish(String(data="not recorded"))
        # /odom is still recorded: once its message is in, the dropped topic had its chance
        odom = talker.create_publisher(Odometry, "/odom", 10)
        assert spin_until(executor, lambda: odom.get_subscription_count() >= 1, timeout=10.0)
        odom.publish(Odometry())
        assert spin_until(executor, lambda: recorder.writer.messages_received >= 6, timeout=10.0)
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        talker.destroy_node()
        rclpy.try_shutdown(context=context)
    got = [(m.topic, m.type_name, getattr(m.msg, "data", None))
           for m in read_bag(tmp_path / "discovered")]
    assert got == [("/recorder_test/discovered", "std_msgs/msg/String", f"hello {i}")
                   for i in range(5)] + [("/odom", "nav_msgs/msg/Odometry", None)]
    metadata = load_metadata_file(tmp_path / "discovered")
    names = {t["topic_metadata"]["name"] for t in metadata["topics_with_message_count"]}
    assert "/rosout" not in names and "/parameter_events" not in names


@pytest.mark.parametrize("namespace, topic", [("/", "/wheel_torques"),
                                              ("/robot1", "/robot1/wheel_torques")])
def test_rclpy_shutdown_closes_the_bag(tmp_path, ros_context, namespace, topic):
    """
    Shutting the context down (what a composed system does last) finishes the bag.

    The default topics are relative: they resolve in the recorder's namespace.
    """
    context = ros_context
    executor = SingleThreadedExecutor(context=context)
    recorder = RecorderNode(context=context, namespace=namespace, parameter_overrides=[
        Parameter("bag_dir", value=str(tmp_path / "shutdown"))])
    talker = rclpy.create_node("recorder_shutdown_talker", context=context)
    pub = talker.create_publisher(Float64MultiArray, topic, 10)
    executor.add_node(recorder)
    executor.add_node(talker)
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() >= 1, timeout=10.0)
        for i in range(3):
            pub.publish(Float64MultiArray(data=[float(i)]))
        assert spin_until(executor, lambda: recorder.writer.messages_received >= 3, timeout=10.0)
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)  # no explicit close() or destroy_node()
    scan = scan_bag(tmp_path / "shutdown")
    assert scan.complete and scan.counts == {topic: 3}
    assert load_metadata_file(tmp_path / "shutdown")["message_count"] == 3


def test_best_effort_publisher_is_recorded(tmp_path, ros_context):
    """
    A package topic is subscribed reliable up front.

    A best-effort publisher makes the recorder re-subscribe best effort (a reliable reader
    never matches it).
    """
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo

    context = ros_context
    executor = SingleThreadedExecutor(context=context)
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter("bag_dir", value=str(tmp_path / "be")),
        Parameter("topics", value=["/camera/camera_info"]),
        Parameter("discovery_period", value=0.1)])
    talker = rclpy.create_node("recorder_be_talker", context=context)
    pub = talker.create_publisher(CameraInfo, "/camera/camera_info",
                                  QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor.add_node(recorder)
    executor.add_node(talker)
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() >= 1, timeout=10.0)
        # Best effort drops what is sent before the match has settled on both sides: send one
        # message at a time (width 640, 641, ...) until five have arrived.
        sent = 0

        def send_one() -> None:  # and give it 0.05 s to arrive
            nonlocal sent
            received = recorder.writer.messages_received
            pub.publish(CameraInfo(width=640 + sent, height=480))
            sent += 1
            spin_until(executor, lambda: recorder.writer.messages_received > received,
                       timeout=0.05)
        poll(lambda: recorder.writer.messages_received >= 5, 10.0, spin=send_one, period=0.0)
        assert recorder.writer.messages_received >= 5, f"{sent} sent"
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        talker.destroy_node()
        rclpy.try_shutdown(context=context)
    widths = [m.msg.width for m in read_bag(tmp_path / "be")]
    assert len(widths) >= 5 and widths[-5:] == list(range(widths[-5], widths[-5] + 5)), widths
    topic = load_metadata_file(tmp_path / "be")["topics_with_message_count"][0]["topic_metadata"]
    assert topic["offered_qos_profiles"][0]["reliability"] == "best_effort"
