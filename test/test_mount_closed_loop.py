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
Closed loop with the tilted TurtleBot-class mount.

SimNode, LineDetectorNode and ControllerNode in one executor (lockstep, config/tilted.yaml,
adaptive with its model 50 % off); the true cross-track error of base_link (ground-truth pose)
must drop below 1 cm within 15 s and stay there, and with the believed yaw 5 deg off the yaw
estimate must bring it within 5 mm.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter

from _polling import poll
from conftest import make_executor
from visionpf_ros.core.geometry.camera import GroundLine

pytestmark = pytest.mark.slow  # 40 s closed loops of the three nodes

TILTED_YAML = Path(__file__).resolve().parent.parent / "config" / "tilted.yaml"
ARGS = ["--ros-args", "--params-file", str(TILTED_YAML)]
LINE = GroundLine.from_slope_intercept(1.0, 0.0, 1)


def run_tilted(context, duration: float, detector: list[Parameter] = (),
               controller: list[Parameter] = (), wall_timeout: float = 120.0
               ) -> list[tuple[float, float]]:
    """(sim time [s], cross-track [m]) of every ground-truth pose of a lockstep run."""
    from sim_node.node import SimNode
    from visionpf_ros.nodes.controller import ControllerNode
    from visionpf_ros.nodes.line_detector import LineDetectorNode

    sim = SimNode(context=context, cli_args=ARGS, parameter_overrides=[
        Parameter("timing_mode", value="lockstep"), Parameter("duration", value=duration)])
    nodes = [sim, LineDetectorNode(context=context, cli_args=ARGS,
                                   parameter_overrides=list(detector)),
             ControllerNode(context=context, cli_args=ARGS, parameter_overrides=list(controller),
                            autostart=True)]
    monitor = Node("tilted_loop_monitor", context=context)
    track: list[tuple[float, float]] = []

    def on_pose(msg: PoseStamped) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        track.append((t, LINE.signed_distance(msg.pose.position.x, msg.pose.position.y)))

    monitor.create_subscription(PoseStamped, "/sim/ground_truth/pose", on_pose, 100)
    executor = make_executor(context)
    for node in nodes + [monitor]:
        executor.add_node(node)
    try:
        poll(lambda: sim.finished and track and track[-1][0] >= duration - 1e-6, wall_timeout,
             spin=executor, period=0.05)
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in nodes + [monitor]:
            node.destroy_node()
    assert track and track[-1][0] >= duration - 1e-6, "the run did not finish"
    return track


def test_tilted_mount_converges_within_1_cm_in_15_s(ros_context) -> None:
    track = run_tilted(ros_context, 25.0)
    assert abs(track[0][1] - 0.2) < 1e-3  # 0.2 m to the right of the line: it is on the left
    late = [abs(d) for t, d in track if t >= 15.0]
    assert len(late) > 400 and max(late) < 0.01, max(late)


def test_believed_yaw_5_deg_off_with_the_estimate_within_5_mm(ros_context) -> None:
    # the yaw estimate models features extrapolated from the view: no tape memory (a believed
    # yaw off by 5 deg shifts remembered tape by 5 deg x the distance driven since it was seen)
    track = run_tilted(ros_context, 40.0, [Parameter("camera_beta", value=math.radians(5.0)),
                                           Parameter("odometry_memory", value=0.0)],
                       [Parameter("yaw_estimate", value=True)])
    late = [abs(d) for t, d in track if t >= 30.0]
    assert max(late) <= 0.005, max(late)
