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
The detector in the loop.

SimNode, LineDetectorNode and ControllerNode in one executor (lockstep, config/paper.yaml);
every /line_features must match the simulator's ground truth of the same stamp, for the paper's
camera and for a distorted, offset, colour camera.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.parameter import Parameter

from _polling import poll
from conftest import make_executor

pytestmark = pytest.mark.slow  # the detector in the simulator's loop

PAPER_YAML = Path(__file__).resolve().parent.parent / "config" / "paper.yaml"
ARGS = ["--ros-args", "--params-file", str(PAPER_YAML)]


def run_loop(context, sim_overrides: list[Parameter], frames: int = 25,
             wall_timeout: float = 40.0):
    from sim_node.node import SimNode
    from visionpf_ros.nodes.controller import ControllerNode
    from visionpf_ros.nodes.line_detector import LineDetectorNode

    nodes = [SimNode(context=context, cli_args=ARGS, parameter_overrides=sim_overrides),
             LineDetectorNode(context=context, cli_args=ARGS),
             ControllerNode(context=context, cli_args=ARGS, autostart=True)]
    monitor = Node("detector_loop_monitor", context=context)
    measured: dict[int, tuple[float, float, float]] = {}
    truth: dict[int, tuple[float, float]] = {}

    def stamp_ns(msg: PointStamped) -> int:
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    monitor.create_subscription(PointStamped, "/line_features",
                                lambda m: measured.__setitem__(
                                    stamp_ns(m), (m.point.x, m.point.y, m.point.z)), 50)
    monitor.create_subscription(PointStamped, "/sim/ground_truth/line_features",
                                lambda m: truth.__setitem__(stamp_ns(m), (m.point.x, m.point.y)),
                                50)
    executor = make_executor(context)
    for node in nodes + [monitor]:
        executor.add_node(node)
    try:
        poll(lambda: len(set(measured) & set(truth)) >= frames, wall_timeout, spin=executor,
             period=0.05)
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in nodes + [monitor]:
            node.destroy_node()
    return measured, truth


@pytest.mark.parametrize("name, overrides", [
    ("paper camera, mono8", []),
    ("distorted offset rgb8 camera", [Parameter("distortion", value=[-0.02, 0.001, 0.0, 0.0, 0.0]),
                                      Parameter("camera_d", value=0.3),
                                      Parameter("camera_phi", value=0.5),
                                      Parameter("camera_beta", value=0.2),
                                      Parameter("encoding", value="rgb8")]),
])
def test_features_match_the_ground_truth_in_the_loop(ros_context, name: str,
                                                     overrides: list) -> None:
    measured, truth = run_loop(ros_context, overrides)
    common = sorted(set(measured) & set(truth))
    assert len(common) >= 25, (name, len(measured), len(truth))
    rho_err, theta_err = [], []
    for stamp in common:
        rho, theta, conf = measured[stamp]
        assert not math.isnan(rho) and 0.5 < conf <= 1.0, (name, stamp, measured[stamp])
        rho_err.append(abs(rho - truth[stamp][0]) * 160.0)
        wrapped = (theta - truth[stamp][1] + math.pi) % (2 * math.pi) - math.pi
        theta_err.append(math.degrees(abs(wrapped)))
    assert np.median(rho_err) < 0.5 and max(rho_err) < 1.5, \
        (name, np.median(rho_err), max(rho_err))
    assert np.median(theta_err) < 0.1 and max(theta_err) < 0.3, \
        (name, np.median(theta_err), max(theta_err))
