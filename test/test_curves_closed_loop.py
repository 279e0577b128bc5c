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
Closed loop of the three nodes on curved tape: simulator + line detector + controller.

config/track.yaml's settings (curvature measured by the detector, fed forward by the adaptive
controller with every estimate 50 % off) on a circle of radius 1.5 m, and on an open arc
whose end the robot passes. Judged with /sim/ground_truth/path_error and /controller/state.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from _polling import poll
from conftest import make_executor

pytestmark = pytest.mark.slow  # closed loops of the three nodes on curved tracks

REPO = Path(__file__).resolve().parent.parent
TRACK_YAML = REPO / "config" / "track.yaml"


class Observer(Node):
    def __init__(self, context) -> None:
        super().__init__("curves_observer", context=context)
        self.errors: list[tuple[float, float, float]] = []  # (t, d, s)
        self.states: list[tuple[float, dict[str, float]]] = []
        self.create_subscription(PointStamped, "/sim/ground_truth/path_error", self._on_error,
                                 100)
        self.create_subscription(JointState, "/controller/state", self._on_state, 100)

    def _on_error(self, msg: PointStamped) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.errors.append((t, msg.point.x, msg.point.z))

    def _on_state(self, msg: JointState) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.states.append((t, dict(zip(msg.name, msg.position))))


def run_system(ros_context, duration: float, detector: dict | None = None,
               controller: dict | None = None, **sim_params) -> tuple[Observer, object]:
    from sim_node.node import SimNode
    from visionpf_ros.nodes.controller import ControllerNode
    from visionpf_ros.nodes.line_detector import LineDetectorNode

    cli = ["--ros-args", "--params-file", str(TRACK_YAML)]
    executor = make_executor(ros_context)
    nodes = []
    try:
        observer = Observer(ros_context)
        nodes.append(observer)
        nodes.append(LineDetectorNode(context=ros_context, cli_args=cli, parameter_overrides=[
            Parameter(k, value=v) for k, v in (detector or {}).items()]))
        nodes.append(ControllerNode(context=ros_context, cli_args=cli, autostart=True,
                                    parameter_overrides=[Parameter(k, value=v) for k, v in
                                                         (controller or {}).items()]))
        values = {"timing_mode": "lockstep", "duration": duration, "lockstep_timeout": 2.0,
                  **sim_params}
        sim = SimNode(context=ros_context, cli_args=cli,
                      parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
        nodes.append(sim)
        for node in nodes:
            executor.add_node(node)
        poll(lambda: sim.finished, 150.0, spin=executor, period=0.05)
        for _ in range(20):  # deliver the last messages
            executor.spin_once(timeout_sec=0.01)
        assert sim.finished, f"sim reached only {sim.sim_time_ns * 1e-9:.2f} s in 150 s wall"
        return observer, sim
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()


def test_three_nodes_follow_a_circle_with_curvature_feed_forward(ros_context) -> None:
    radius = 1.5
    observer, _ = run_system(ros_context, 20.0, path_type="arc", path_circle_radius=radius,
                             path_circle_center=[0.0, 0.0], path_arc_start=-math.pi / 2,
                             start_x=0.0, start_y=-radius - 0.2, start_yaw=0.0)
    e = np.array(observer.errors)
    assert e[-1, 0] >= 19.9
    assert abs(e[0, 1] - 0.2) < 1e-9  # started 0.2 m outside the circle
    late = e[e[:, 0] >= 12.0]
    assert np.max(np.abs(late[:, 1])) < 0.03, np.max(np.abs(late[:, 1]))  # on the circle
    s = np.unwrap(e[:, 2], period=2 * math.pi * radius)
    assert s[-1] - s[0] > 6.0  # it went round
    states = [state for t, state in observer.states if t >= 1.0]
    assert all(state["line_lost"] == 0.0 and state["active"] == 1.0 for state in states)
    kappa = np.array([state["kappa"] for t, state in observer.states if t >= 12.0])
    assert abs(np.median(kappa) - 1.0 / radius) < 0.05 / radius  # image curvature, h = 1 m


def test_the_robot_stops_past_the_end_of_an_open_arc(ros_context) -> None:
    """The path's end is a lost line: the law stops, the safety stop (brake) brings it to rest."""
    # an arc of radius 1.5 m from 0.3 rad behind the robot: the tape ends 2.36 m ahead; no
    # stop at the end it sees (that stop: test_floor_closed_loop.py), so the line is lost
    observer, _ = run_system(ros_context, 12.0, {}, {"regulate_tape_end": False},
                             path_type="arc", path_circle_radius=1.5,
                             path_circle_center=[0.0, 0.0], path_arc_start=-math.pi / 2 - 0.3,
                             path_arc_angle=math.pi / 2 + 0.3, start_x=0.0, start_y=-1.5,
                             start_yaw=0.0)
    e = np.array(observer.errors)
    assert np.max(np.abs(e[e[:, 0] < 4.0][:, 1])) < 0.06  # followed while there was tape
    states = observer.states
    stopped = [t for t, state in states if state["active"] == 0.0 and t > 1.0]
    assert stopped, "the controller never stopped"
    t_stop = stopped[0]
    # at 0.5 m/s the end (2.36 m) is passed after ~5 s; zero torque follows within the
    # feature timeout, and stays
    assert 4.0 < t_stop < 8.0, t_stop
    after = [state for t, state in states if t >= t_stop]
    assert all(state["active"] == 0.0 for state in after)  # the law never resumed
    assert any(state["line_lost"] == 1.0 for state in after)
    assert abs(after[-1]["v"]) < 0.05  # braked to rest (stop_mode brake, the default)
