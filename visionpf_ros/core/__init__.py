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
ROS-free algorithms, one subpackage per concern; nothing here imports rclpy.

- ``geometry``: the camera model, the camera mount, paths on the floor;
- ``vision``: the floor view, the tape finder, the line detector, frame order;
- ``control``: the robot model, feature dynamics, the laws, the predictor, the supervisor;
- ``viz``: what the 3D view shows;
- ``monitoring``: node health for ``/diagnostics``;
- ``parameters``, ``validation``: the declarative parameter layer and argument checks.

``line_detection`` re-exports the detector's public API under its long-standing name.
"""
