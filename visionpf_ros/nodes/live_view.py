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
live_view: forwards the system's topics to a Foxglove WebSocket server (``visionpf_ros.live``).

What foxglove_bridge does for a ROS install, in-process: one raw subscription per topic the
recorder records by default (``topics.RECORDED``: camera, features, torques, controller
state, markers, diagnostics, ground truth), each message handed to
:class:`visionpf_ros.live.LiveBridge` with the node clock's time (sim time under
``use_sim_time``). The bridge is made by the caller, so one server outlives the nodes of
several runs (the experiment's cases); the node never closes it.
"""
from __future__ import annotations

from typing import Any, Iterable, Optional

from rclpy.node import Node
from rclpy.qos import QoSProfile

from visionpf_ros import topics
from visionpf_ros.live import LiveBridge
from visionpf_ros.nodes.recorder import message_class

LIVE_QOS_DEPTH = 10  # a viewer wants the newest messages, not a backlog


class LiveViewNode(Node):
    """Subscribes ``served`` topics (default: the recorded ones) and forwards them."""

    def __init__(self, bridge: LiveBridge, served: Optional[Iterable[tuple[str, str]]] = None,
                 node_name: str = "live_view", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self.bridge = bridge
        self._subs = []
        for topic, type_name in (topics.RECORDED.items() if served is None else served):
            name = self.resolve_topic_name(topic)
            bridge.advertise(name, type_name)
            self._subs.append(self.create_subscription(
                message_class(type_name), name,
                lambda data, name=name: bridge.forward(
                    name, data, self.get_clock().now().nanoseconds),
                QoSProfile(depth=LIVE_QOS_DEPTH), raw=True))
        self.get_logger().info(f"live view of {len(self._subs)} topics on {bridge.address}")
