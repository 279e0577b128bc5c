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
The live view's server side without ROS: a Foxglove WebSocket server fed with CDR messages.

``LiveBridge`` starts the Foxglove SDK's server (``foxglove-sdk``, the WebSocket protocol
Foxglove opens as "Foxglove WebSocket"), advertises one channel per topic with the topic's ROS 2
schema (encoding ``ros2msg``, the ``.msg`` text the recorder writes into bags, ``cdr``
messages), and forwards each serialized message as it came. A raw ``sensor_msgs/Image`` topic
``T`` is served as ``T/compressed`` (``sensor_msgs/CompressedImage``, jpeg), the name the
recorder gives it in a bag, so config/foxglove_layout.json works on the live view as on a bag;
it is compressed only while a client is subscribed. Messages of a topic nobody watches cost a
dictionary look-up.
"""
from __future__ import annotations

import threading
from typing import Callable, Optional

from visionpf_ros.recording import image_compression
from visionpf_ros.recording.msgdefs import full_type_name, message_definition

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765
LIVE_DEFAULT = f"{DEFAULT_HOST}:{DEFAULT_PORT}"  # what --live alone serves on
LIVE_JPEG_QUALITY = 80  # a picture to look at; the ~60 KiB frames keep the socket light


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); ValueError with the reason for anything else."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host = DEFAULT_HOST
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"expected [HOST:]PORT with a port in 0..65535, got {text!r}")
    return host or DEFAULT_HOST, int(port)


class LiveBridge:
    """A running Foxglove WebSocket server and its channels; ``close()`` stops it."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = "visionpf_ros", jpeg_quality: int = LIVE_JPEG_QUALITY) -> None:
        import foxglove  # an optional dependency: only the live view needs it

        self._foxglove = foxglove
        self._jpeg_quality = int(jpeg_quality)
        self._lock = threading.Lock()
        self._channels: dict[str, tuple[object, Optional[Callable[[bytes], bytes]]]] = {}
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own types
            raise OSError(f"cannot serve the live view on {host}:{port}: {exc}") from None
        self.host = host

    @property
    def port(self) -> int:
        """Return the port the server listens on (the one asked for, or the kernel's for 0)."""
        return self.server.port

    @property
    def address(self) -> str:
        """Return ``ws://host:port``, what Foxglove's "Open connection" wants."""
        return f"ws://{self.host}:{self.port}"

    def served_as(self, topic: str, type_name: str) -> tuple[str, str]:
        """Return (channel topic, schema name) of a ROS topic: raw images as ``T/compressed``."""
        return image_compression.recorded_as(topic, full_type_name(type_name), "jpeg")

    def advertise(self, topic: str, type_name: str) -> str:
        """Create the channel of ``topic`` once; return the topic it is served on."""
        served, schema_name = self.served_as(topic, type_name)
        with self._lock:
            if topic in self._channels:
                return served
            schema = self._foxglove.Schema(name=schema_name, encoding="ros2msg",
                                           data=message_definition(schema_name).encode("utf-8"))
            channel = self._foxglove.Channel(served, message_encoding="cdr", schema=schema)
            convert = image_compression.converter(full_type_name(type_name), "jpeg",
                                                  self._jpeg_quality)
            self._channels[topic] = (channel, convert)
        return served

    def forward(self, topic: str, cdr: bytes, log_time_ns: int) -> bool:
        """Send one serialized message of an advertised topic; False if nobody is subscribed."""
        channel, convert = self._channels[topic]
        if not channel.has_sinks():
            return False
        if convert is not None:
            try:
                cdr = convert(cdr)
            except ValueError:
                return False  # not an image the codec takes: nothing to show
        channel.log(bytes(cdr), log_time=int(log_time_ns))
        return True

    def close(self) -> None:
        """Close the channels and stop the server."""
        with self._lock:
            for channel, _ in self._channels.values():
                channel.close()
            self._channels.clear()
        self.server.stop()
