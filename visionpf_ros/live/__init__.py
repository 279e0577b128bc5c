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
The live view: the system's topics served to Foxglove over its WebSocket protocol (no rclpy).

``bridge.LiveBridge`` is the server (the Foxglove SDK's); ``visionpf_ros.nodes.live_view`` is
the node that subscribes and forwards. See docs/ros_interfaces.md, section 7.
"""
from .bridge import DEFAULT_HOST, DEFAULT_PORT, LIVE_DEFAULT, LiveBridge, parse_address

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "LIVE_DEFAULT", "LiveBridge", "parse_address"]
