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
A forward camera on a curved tape (issue 28).

config/tilted_track.yaml's mount (0.15 m up, 40 deg down, the floor from 0.17 m ahead) on the
S-curve world (0.6 m and 1.5 m arcs, open at both ends), 0.5 m/s, the adaptive law with
feed-forward and its model 50 % off.

The tape under the robot is out of view: the detector carries the tape it saw ahead under the
robot by odometry (``odometry_memory``). Through the core loop and through the three real
nodes in one executor (lockstep): the robot follows both arcs within 4 cm and stops at the end.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter

from _polling import poll
from sim_node import closed_loop
from sim_node.world import load_world
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.core.run_metrics import trace_metrics
from visionpf_ros.experiment import run as experiment
from visionpf_ros.experiment.track import tape_path
from visionpf_ros.sweep.spec import node_values

pytestmark = pytest.mark.slow  # 20 sim s closed loops with a forward camera's frames

CONFIG = Path(__file__).resolve().parent.parent / "config"
TILTED_TRACK = CONFIG / "tilted_track.yaml"
SCURVE = CONFIG / "worlds" / "scurve.yaml"
DURATION = 20.0


def _tree(memory: float = 0.5):
    base = paramfile.merge_trees(paramfile.load_parameter_file(TILTED_TRACK),
                                 {"sim_node": {"world_file": str(SCURVE)},
                                  "line_detector": {"odometry_memory": memory}})
    case = experiment.load_cases(experiment.default_cases_file(TILTED_TRACK))["adaptive_ff"]
    return experiment.case_tree(base, case, Path("unused"), DURATION, 0, 0.5)


def test_core_loop_follows_the_s_curve_and_stops_at_its_end() -> None:
    tree = _tree()
    trace = closed_loop.run(*(node_values(tree, n) for n in SYSTEM.closed_loop))
    metrics = trace_metrics(trace, "forward", tape_path(node_values(tree, "sim_node")))
    assert metrics.cross_track_rms_cm <= 1.5 and metrics.cross_track_max_cm <= 4.0, metrics
    assert abs(metrics.end_overshoot_m) <= 0.05, metrics.end_overshoot_m


def test_without_the_memory_the_forward_camera_loses_the_first_bend() -> None:
    tree = _tree(memory=0.0)
    trace = closed_loop.run(*(node_values(tree, n) for n in SYSTEM.closed_loop))
    metrics = trace_metrics(trace, "no memory", tape_path(node_values(tree, "sim_node")))
    assert metrics.end_overshoot_m < -1.0, metrics   # stopped far before the end


def test_the_three_nodes_follow_the_s_curve_with_a_forward_camera(
        ros_context, ros_executor) -> None:
    from sim_node.node import SimNode
    from visionpf_ros.nodes.controller import ControllerNode
    from visionpf_ros.nodes.line_detector import LineDetectorNode

    args = ["--ros-args", "--params-file", str(TILTED_TRACK)]
    case = [Parameter("mode", value="adaptive"), Parameter("mass", value=5.0),
            Parameter("inertia", value=0.5), Parameter("gamma", value=0.5)]
    sim = SimNode(context=ros_context, cli_args=args, parameter_overrides=[
        Parameter("timing_mode", value="lockstep"), Parameter("duration", value=DURATION),
        Parameter("world_file", value=str(SCURVE))])
    nodes = [sim, LineDetectorNode(context=ros_context, cli_args=args),
             ControllerNode(context=ros_context, cli_args=args, parameter_overrides=case,
                            autostart=True)]
    path = load_world(SCURVE).tapes[0].path
    monitor = Node("forward_camera_monitor", context=ros_context)
    poses: list[tuple[float, float, float]] = []   # (t, cross-track [m], arc length [m])

    def on_pose(msg: PoseStamped) -> None:
        near = path.nearest(msg.pose.position.x, msg.pose.position.y)
        poses.append((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                      near.distance, near.s + near.beyond_end))

    monitor.create_subscription(PoseStamped, "/sim/ground_truth/pose", on_pose, 100)
    for node in nodes + [monitor]:   # the fixture destroys them
        ros_executor.add_node(node)
    poll(lambda: sim.finished and poses and poses[-1][0] >= DURATION - 1e-6, 240.0,
         spin=ros_executor, period=0.05)
    assert poses and poses[-1][0] >= DURATION - 1e-6, "the run did not finish"
    t, d, s = (np.array(column) for column in zip(*poses))
    on_track = (s >= 1.0) & (s <= path.length)      # from the first arc to the end
    assert np.max(np.abs(d[on_track])) <= 0.04, np.max(np.abs(d[on_track]))
    assert math.isclose(s[-1], path.length, abs_tol=0.05), (s[-1], path.length)
