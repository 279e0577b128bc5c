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
The live view, watched by a Foxglove WebSocket client (test/_foxglove_client.py) on 127.0.0.1.

The bridge advertises the ROS 2 schemas and the layout's topic names, forwards CDR as it came
(images as CompressedImage on ``T/compressed``); the whole system in lockstep streams camera
frames and features to a connected client while it runs.
"""
from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import PointStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CompressedImage, Image

from _foxglove_client import FoxgloveClient
from _polling import poll
from visionpf_ros.core.vision import image_codec
from visionpf_ros.live import LiveBridge, parse_address

pytest.importorskip("foxglove")


def test_address_is_host_and_port_or_a_port() -> None:
    assert parse_address("9000") == ("127.0.0.1", 9000)
    assert parse_address("0.0.0.0:8765") == ("0.0.0.0", 8765)
    assert parse_address(":0") == ("127.0.0.1", 0)
    with pytest.raises(ValueError, match=r"\[HOST:\]PORT"):
        parse_address("localhost:http")
    with pytest.raises(ValueError, match="0..65535"):
        parse_address("70000")


@pytest.fixture
def bridge():
    live = LiveBridge("127.0.0.1", 0)
    yield live
    live.close()


def test_bridge_serves_ros2_schemas_and_forwards_cdr(bridge: LiveBridge) -> None:
    assert bridge.advertise("/line_features", "geometry_msgs/msg/PointStamped") == \
        "/line_features"
    assert bridge.advertise("/camera/image_raw", "sensor_msgs/msg/Image") == \
        "/camera/image_raw/compressed"
    features = PointStamped()
    features.header.stamp.sec, features.point.x, features.point.z = 4, 0.25, 0.9
    image = Image(height=48, width=64, encoding="mono8", step=64, data=bytes(range(64)) * 48)
    image.header.frame_id = "camera_optical_frame"
    assert not bridge.forward("/line_features", serialize_message(features), 1)  # nobody yet
    client = FoxgloveClient(bridge.port)
    try:
        assert poll(lambda: len(client.advertised) == 2, 5.0), client.advertised
        assert client.protocol == "foxglove.sdk.v1" and client.server_info["op"] == "serverInfo"
        channel = client.advertised["/camera/image_raw/compressed"]
        assert (channel["encoding"], channel["schemaName"], channel["schemaEncoding"]) == \
            ("cdr", "sensor_msgs/msg/CompressedImage", "ros2msg")
        assert "string format" in channel["schema"] and "MSG: std_msgs/Header" in channel["schema"]
        client.subscribe("/line_features")
        client.subscribe("/camera/image_raw/compressed")
        got = poll(lambda: client.received("/line_features")
                   and client.received("/camera/image_raw/compressed"), 5.0,
                   spin=lambda: (bridge.forward("/line_features", serialize_message(features),
                                                7_000_000_000),
                                 bridge.forward("/camera/image_raw", serialize_message(image),
                                                7_000_000_000)), period=0.05)
        assert got, "no message data arrived"
        log_time, payload = client.received("/line_features")[0]
        assert log_time == 7_000_000_000
        out = deserialize_message(payload, PointStamped)
        assert (out.header.stamp.sec, out.point.x, out.point.z) == (4, 0.25, 0.9)
        frame = deserialize_message(client.received("/camera/image_raw/compressed")[0][1],
                                    CompressedImage)
        assert frame.format == "mono8; jpeg compressed mono8"
        assert frame.header.frame_id == "camera_optical_frame"
        assert image_codec.decode(frame.format, bytes(frame.data)).width == 64
    finally:
        client.close()


def test_a_port_in_use_is_one_clear_error(bridge: LiveBridge) -> None:
    with pytest.raises(OSError, match=f"cannot serve the live view on 127.0.0.1:{bridge.port}"):
        LiveBridge("127.0.0.1", bridge.port)


def test_the_live_view_streams_a_lockstep_run(tmp_path, bridge: LiveBridge) -> None:
    """The whole system in one process with the live node; a client watches it as it runs."""
    from visionpf_ros.bringup import params as paramfile
    from visionpf_ros.bringup.domains import claim_ros_domain
    from visionpf_ros.bringup.system import InProcessSystem, default_params_file
    from visionpf_ros.nodes.live_view import LiveViewNode

    overlay = paramfile.write_parameter_file(tmp_path / "overlay.yaml", paramfile.merge_trees({}, {
        "sim_node": {"timing_mode": "lockstep", "duration": 3.0},
        "line_detector": {"publish_debug_image": True},
        "recorder": {"bag_dir": str(tmp_path / "bag")},
    }))
    client = FoxgloveClient(bridge.port)
    domain, lock = claim_ros_domain()
    try:
        with lock, InProcessSystem([default_params_file(), overlay], log_level="warn",
                                   domain_id=domain) as system:
            system.add_node(LiveViewNode(bridge, context=system.context))
            wanted = ("/camera/image_raw/compressed", "/line_detector/debug_image/compressed",
                      "/line_features", "/wheel_torques", "/visualizer/markers/world")
            assert system.spin_until(lambda: all(t in client.advertised for t in wanted),
                                     timeout=10.0), sorted(client.advertised)
            for topic in wanted:
                client.subscribe(topic)
            sim = system.nodes["sim_node"]
            assert system.spin_until(
                lambda: all(client.received(t) for t in wanted) or sim.finished, timeout=60.0)
            streamed_before_the_end = {t: len(client.received(t)) for t in wanted}
            system.spin_until(lambda: sim.finished, timeout=60.0)
        assert all(streamed_before_the_end.values()), streamed_before_the_end
        frame = deserialize_message(client.received("/camera/image_raw/compressed")[-1][1],
                                    CompressedImage)
        pixels = image_codec.decode(frame.format, bytes(frame.data))
        assert (pixels.width, pixels.height, pixels.encoding) == (640, 480, "mono8")
        features = [deserialize_message(p, PointStamped)
                    for _, p in client.received("/line_features")]
        assert all(not math.isnan(f.point.x) and f.point.z > 0.5 for f in features)
    finally:
        client.close()
