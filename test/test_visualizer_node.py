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
Test the visualizer in the closed loop.

SimNode, LineDetectorNode, ControllerNode in lockstep, the paper's scenario: the markers'
frames, and their geometry against the simulator's ground truth, in ``world`` and in ``odom``
(the start pose (0, -2), yaw 0, is odom's origin); and the /diagnostics of every node of that
loop.
"""
from __future__ import annotations

import math
import statistics
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from visualization_msgs.msg import Marker, MarkerArray

from _polling import poll
from _visualizer_helpers import start_controller
from conftest import make_executor
from visionpf_ros import topics
from visionpf_ros.core.control.approach import ApproachAngle
from visionpf_ros.core.geometry.camera import GroundLine, line_features, wrap_angle
from visionpf_ros.core.viz.scene import (APPROACH, DESIRED_PATH, DETECTED_LINE, FOOTPRINT,
                                         PREDICTED_LINE, TRACE, yaw_from_quaternion)

pytestmark = pytest.mark.slow  # a closed loop recorded to a bag first

PAPER_YAML = Path(__file__).resolve().parent.parent / "config" / "paper.yaml"
ARGS = ["--ros-args", "--params-file", str(PAPER_YAML)]
LINE = GroundLine.from_slope_intercept(1.0, 0.0)   # y = x (paper.yaml)
START = (0.0, -2.0)                                # odom's origin in world, yaw 0
SIM_SECONDS = 3.0


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.fixture(scope="module")
def bag_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("visualizer") / "bag"


@pytest.fixture(scope="module")
def run(ros_module_context, bag_dir):
    from sim_node.node import SimNode
    from visionpf_ros.nodes.line_detector import LineDetectorNode
    from visionpf_ros.nodes.recorder import RecorderNode
    from visionpf_ros.nodes.visualizer import VisualizerNode

    context = ros_module_context
    sim = SimNode(context=context, cli_args=ARGS + ["-p", "timing_mode:=lockstep"])
    nodes = [sim, LineDetectorNode(context=context, cli_args=ARGS + [
                 "-p", "publish_debug_image:=true"]),
             VisualizerNode(context=context, cli_args=ARGS),
             RecorderNode(context=context, cli_args=ARGS + ["-p", f"bag_dir:={bag_dir}"])]
    monitor = Node("visualizer_monitor", context=context)
    arrays: dict[str, list[MarkerArray]] = {"odom": [], "world": []}
    poses: dict[int, tuple[float, float, float]] = {}
    monitor.create_subscription(MarkerArray, topics.MARKERS_ODOM, arrays["odom"].append, 50)
    monitor.create_subscription(MarkerArray, topics.MARKERS_WORLD, arrays["world"].append, 50)

    def on_pose(m: PoseStamped) -> None:
        q = m.pose.orientation
        poses[_ns(m.header.stamp)] = (m.pose.position.x, m.pose.position.y,
                                      yaw_from_quaternion(q.x, q.y, q.z, q.w))

    monitor.create_subscription(PoseStamped, topics.GROUND_TRUTH_POSE, on_pose, 100)
    diagnostics: dict[str, list[DiagnosticStatus]] = {}
    monitor.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, lambda m: [
        diagnostics.setdefault(st.name, []).append(st) for st in m.status], 50)

    def sim_reported() -> bool:  # the simulator's diagnostics run on the wall clock
        return any(int(_values(st)["lockstep torque waits"]) > 0
                   for st in diagnostics.get("sim_node: simulation", []))

    def visualizer_reported() -> bool:
        return any(st.level == DiagnosticStatus.OK and int(_values(st)["odometry messages"]) > 0
                   for st in diagnostics.get("visualizer: markers", []))
    executor = make_executor(context)
    for node in nodes + [monitor]:
        executor.add_node(node)
    controller = start_controller(context, executor, ARGS)
    try:
        poll(lambda: poses and max(poses) >= SIM_SECONDS * 1e9 and sim_reported()
             and visualizer_reported(), 60.0, spin=executor, period=0.05)
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in nodes + [monitor, controller]:
            node.destroy_node()
    assert poses and max(poses) >= SIM_SECONDS * 1e9, "the lockstep loop did not run"
    return arrays, poses, diagnostics


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _by_ns(array: MarkerArray) -> dict[str, Marker]:
    return {m.ns: m for m in array.markers}


def _last_with_trace(arrays: list[MarkerArray]) -> MarkerArray:
    return [a for a in arrays if TRACE in {m.ns for m in a.markers}][-1]


def _pose_at(poses, stamp_ns):
    return poses[max(s for s in poses if s <= stamp_ns)]


def _dist_to_line(x: float, y: float) -> float:
    return abs(LINE.signed_distance(x, y))


def test_frames_and_namespaces(run):
    """Every array: every marker but the trace; the trace once per trace_period (1 s)."""
    arrays, _, _ = run
    for frame, names in (("world", {DESIRED_PATH, FOOTPRINT, DETECTED_LINE, PREDICTED_LINE,
                                    APPROACH}),
                         ("odom", {FOOTPRINT, DETECTED_LINE, PREDICTED_LINE, APPROACH})):
        assert len(arrays[frame]) >= 10, frame  # 10 Hz of sim time
        last = arrays[frame][-1]
        assert {m.header.frame_id for m in last.markers} == {frame}
        assert {m.ns for m in last.markers} - {TRACE} == names
        assert all(m.action == Marker.ADD for m in last.markers), frame
        assert all({m.ns for m in a.markers} - {TRACE} == names for a in arrays[frame][1:])
        traced = [_ns(a.markers[0].header.stamp) * 1e-9 for a in arrays[frame]
                  if TRACE in {m.ns for m in a.markers}]
        assert len(traced) >= SIM_SECONDS - 1, (frame, traced)
        assert all(abs(b - a - 1.0) < 1e-6 for a, b in zip(traced, traced[1:])), traced
        trace = _by_ns(_last_with_trace(arrays[frame]))[TRACE]
        assert trace.action == Marker.ADD and len(trace.points) > 20  # one per 2 cm


def test_world_markers_match_the_ground_truth(run):
    arrays, poses, _ = run
    checked = 0
    for array in arrays["world"][-10:]:
        shapes = _by_ns(array)
        x, y, yaw = _pose_at(poses, _ns(array.markers[0].header.stamp))
        # the desired path: the true features projected through the true pose
        assert all(_dist_to_line(p.x, p.y) < 1e-6 for p in shapes[DESIRED_PATH].points)
        # the detected line: a frame's (rho, theta) through the pose of its stamp
        assert all(_dist_to_line(p.x, p.y) < 0.02 for p in shapes[DETECTED_LINE].points)
        # between frames the prediction (with the estimate gamma_hat) stays close
        assert all(_dist_to_line(p.x, p.y) < 0.08 for p in shapes[PREDICTED_LINE].points)
        corners = shapes[FOOTPRINT].points[1:5]
        centre = (sum(p.x for p in corners) / 4, sum(p.y for p in corners) / 4)
        assert math.dist(centre, (x, y)) < 0.03
        # the approach arrow: yaw + e = psi - delta(rho) of the true pose
        a, b = shapes[APPROACH].points
        rho, _ = line_features(x, y, yaw, LINE)
        delta = ApproachAngle(theta_a=math.pi / 4, k_delta=1.0).evaluate(rho, 1.0)[0]
        heading = math.atan2(b.y - a.y, b.x - a.x)
        assert abs(wrap_angle(heading - (LINE.heading - delta))) < 0.08
        checked += 1
    assert checked == 10
    traced = _last_with_trace(arrays["world"])  # the trace: from the start to its stamp's pose
    trace = _by_ns(traced)[TRACE].points
    x, y, _ = _pose_at(poses, _ns(traced.markers[0].header.stamp))
    assert math.dist((trace[0].x, trace[0].y), START) < 0.03
    assert math.dist((trace[-1].x, trace[-1].y), (x, y)) < 0.05


def test_odom_markers_are_the_world_ones_shifted_by_the_start_pose(run):
    arrays, poses, _ = run
    for array in arrays["odom"][-10:]:
        shapes = _by_ns(array)
        x, y, _ = _pose_at(poses, _ns(array.markers[0].header.stamp))
        # odom = world - start (noise-free odometry, yaw 0 at the start): small drift only
        for p in shapes[DETECTED_LINE].points:
            assert _dist_to_line(p.x + START[0], p.y + START[1]) < 0.03
        corners = shapes[FOOTPRINT].points[1:5]
        centre = (sum(p.x for p in corners) / 4 + START[0],
                  sum(p.y for p in corners) / 4 + START[1])
        assert math.dist(centre, (x, y)) < 0.05
    trace = _by_ns(_last_with_trace(arrays["odom"]))[TRACE].points
    assert math.dist((trace[0].x, trace[0].y), (0, 0)) < 0.03


def test_every_node_of_the_loop_reports_on_diagnostics(run):
    """
    Find an OK status of each node with the loop's numbers.

    Under load, a lockstep timeout may turn one status WARN: the test looks for the OK ones.
    """
    _, _, diagnostics = run

    def ok(name):
        found = [s for s in diagnostics[name] if s.level == DiagnosticStatus.OK]
        assert found, [(s.level, s.message) for s in diagnostics[name]]
        return found

    sims = [s for s in ok("sim_node: simulation")
            if int(_values(s)["lockstep torque waits"]) > 0]
    values = _values(sims[-1])
    assert sims[-1].message == "running" and values["timing mode"] == "lockstep"
    assert float(values["real-time factor"]) > 0.0
    assert int(values["lockstep feature waits"]) > 0 and values["lockstep timeouts"] == "0"
    ctrl = ok("controller: control")[-1]
    values = _values(ctrl)
    assert ctrl.message == "controlling"
    assert values["lifecycle state"] == "active" and values["mode"] == "adaptive"
    assert float(values["tick rate [Hz]"]) == pytest.approx(100.0, rel=0.05)  # sim time
    assert float(values["tick period max [ms]"]) == pytest.approx(10.0, abs=0.01)
    assert values["adaptation"] == "on" and float(values["odometry age [s]"]) <= 0.02
    dets = ok("line_detector: line detection")
    assert _values(dets[-1])["line in view"] == "true"
    # one window's rate counts the frames taken in one node-clock second: under load they are
    # taken in bursts and one window has read 12.1 Hz, so the windows' median is the rate
    rates = [float(_values(s)["frame rate [Hz]"]) for s in dets]
    assert statistics.median(rates) == pytest.approx(10.0, rel=0.15), rates
    viz = [s for s in ok("visualizer: markers") if int(_values(s)["odometry messages"]) > 0]
    assert viz, [(s.level, s.message) for s in diagnostics["visualizer: markers"]]
    values = _values(viz[-1])
    assert viz[-1].message == "publishing markers" and viz[-1].hardware_id == "/visualizer"
    assert int(values["marker arrays in odom"]) > 0 and int(values["marker arrays in world"]) > 0
    assert int(values["ground truth pose messages"]) > 0
    assert int(values["line features messages"]) > 0


def test_the_layout_panels_drawn_from_the_recorded_bag(run, bag_dir, tmp_path):
    """The recorder took the markers, /diagnostics and the debug image by default."""
    from visionpf_ros.experiment import foxglove

    panels = foxglove.read_panels(bag_dir, at=2.0)
    assert panels["image_topic"] == topics.DETECTOR_DEBUG_IMAGE
    # stored by the recorder as image_transport's compressed stream (png by default)
    assert panels["image"].format == "bgr8; png compressed bgr8"
    from visionpf_ros.core.vision.image_codec import decode
    pixels = decode(panels["image"].format, bytes(panels["image"].data))
    assert (pixels.encoding, pixels.width, pixels.height) == ("bgr8", 640, 480)
    assert {m.ns for m in panels["markers"].markers} >= {DESIRED_PATH, DETECTED_LINE, TRACE}
    assert {"sim_node: simulation", "controller: control", "line_detector: line detection",
            "recorder: recording"} <= set(panels["statuses"])
    for key in ("feat", "truth", "torques", "state"):
        assert len(panels["series"][key]) > 10, key
    out = foxglove.render(bag_dir, tmp_path / "panels.png", at=2.0)
    assert out.stat().st_size > 50_000
