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
visionpf_ros.core.viz.scene against ground truth, without DDS.

The projection of features back to the floor inverts camera.line_features, segments, footprint,
approach arrow, trace, history.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from visionpf_ros.core.control.approach import ApproachAngle
from visionpf_ros.core.geometry.camera import CameraMount, GroundLine, line_features, wrap_angle
from visionpf_ros.core.viz.scene import (APPROACH, DESIRED_PATH, DETECTED_LINE, FOOTPRINT,
                                         NAMESPACES, PREDICTED_LINE, TRACE, VISUALIZER_PARAMETERS,
                                         ConvertedTrace, Periodic, Pose2D, PoseHistory,
                                         SceneInput, Trace, VisualizerConfig,
                                         approach_arrow, footprint, line_from_features,
                                         scene_shapes, segment, yaw_from_quaternion)

REPO = Path(__file__).resolve().parent.parent
coord = st.floats(-20.0, 20.0)
angle = st.floats(-math.pi, math.pi)


def on_line(line: GroundLine, x: float, y: float) -> float:
    return abs(line.signed_distance(x, y))


@given(coord, coord, angle, coord, coord, angle, st.floats(0.2, 5.0), st.floats(0.0, 1.0),
       angle, st.floats(-0.5, 0.5))
def test_line_from_features_inverts_line_features(x, y, yaw, lx, ly, heading, h, d, phi, beta):
    mount = CameraMount(height=h, d=d, phi=phi, beta=beta)
    truth = GroundLine(lx, ly, heading)
    pose = Pose2D(x, y, yaw)
    rho, theta = line_features(x, y, yaw, truth, mount)
    back = line_from_features(pose, rho, theta, mount)
    assert abs(wrap_angle(back.heading - truth.heading)) < 1e-9
    assert on_line(truth, back.x0, back.y0) < 1e-7
    # and its features are the same again
    assert line_features(x, y, yaw, back, mount) == pytest.approx((rho, theta), abs=1e-9)


def test_segment_is_centred_on_the_foot_of_the_perpendicular():
    line = GroundLine.from_slope_intercept(1.0, 0.0)  # y = x, travelled towards +x
    a, b = segment(line, 0.0, -2.0, 1.5)
    for p in (a, b):
        assert on_line(line, p[0], p[1]) < 1e-12 and p[2] == 0.0
    assert math.dist(a, b) == pytest.approx(3.0)
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    assert mid == pytest.approx((-1.0, -1.0))
    assert b[0] > a[0]  # in the direction of travel


def test_footprint_and_approach_arrow():
    pose = Pose2D(1.0, 2.0, math.pi / 2)
    pts = footprint(pose, 0.8, 1.0)
    assert pts[0][:2] == pytest.approx((1.0, 2.4))  # front centre, 0.4 m ahead
    corners = pts[1:5]
    assert (sum(p[0] for p in corners) / 4, sum(p[1] for p in corners) / 4) == \
        pytest.approx((1.0, 2.0))
    assert math.dist(corners[0], corners[1]) == pytest.approx(0.8)   # along the body (y here)
    start, end = approach_arrow(pose, 0.3, 0.6)
    assert start[:2] == (1.0, 2.0)
    assert math.atan2(end[1] - 2.0, end[0] - 1.0) == pytest.approx(math.pi / 2 + 0.3)
    assert math.dist(start, end) == pytest.approx(0.6)


@given(coord, coord, angle, st.floats(-3.0, 3.0), st.floats(0.1, math.pi / 2))
def test_approach_arrow_points_along_psi_minus_delta(x, y, yaw, offset, theta_a):
    """Point along yaw + e = psi - delta(rho): the heading the approach angle asks for (eq. 7)."""
    line = GroundLine(0.0, offset, 0.3)
    rho, theta = line_features(x, y, yaw, line)
    delta = ApproachAngle(theta_a=theta_a, k_delta=1.0).evaluate(rho, 1.0)[0]
    start, end = approach_arrow(Pose2D(x, y, yaw), theta - delta, 1.0)
    heading = math.atan2(end[1] - start[1], end[0] - start[0])
    assert abs(wrap_angle(heading - (line.heading - delta))) < 1e-9


def test_trace_decimates_and_keeps_the_newest():
    t = Trace(step=0.1, max_points=3)
    for i in range(10):
        t.add(0.01 * i, 0.0)  # 9 cm in all: one point
    assert t.points == ((0.0, 0.0, 0.0),)
    for i in range(1, 6):
        t.add(float(i), 0.0)
    assert [p[0] for p in t.points] == [3.0, 4.0, 5.0]
    t.clear()
    assert t.points == ()


def test_converted_trace_converts_each_point_once_and_follows_drops_and_clears():
    calls = []

    def convert(p):
        calls.append(p)
        return ("msg", p[0])

    t, converted = Trace(step=0.1, max_points=4), ConvertedTrace(convert)
    assert converted.of(t) == []
    for i in range(3):
        t.add(float(i), 0.0)
    assert converted.of(t) == [("msg", 0.0), ("msg", 1.0), ("msg", 2.0)]
    assert converted.of(t) == [("msg", 0.0), ("msg", 1.0), ("msg", 2.0)] and len(calls) == 3
    for i in range(3, 7):  # past max_points: the oldest go, as in the trace
        t.add(float(i), 0.0)
    assert converted.of(t) == [("msg", x) for x, _, _ in t.points] and len(calls) == 7
    assert [x for _, x in converted.of(t)] == [3.0, 4.0, 5.0, 6.0]
    t.clear()
    t.add(9.0, 0.0)
    assert converted.of(t) == [("msg", 9.0)]
    assert t.newest(5) == ((9.0, 0.0, 0.0),) and t.newest(0) == ()


def test_periodic_says_yes_once_per_period_and_again_when_time_goes_back():
    due = Periodic(10)
    assert [t for t in range(1, 31) if due(t)] == [1, 11, 21]  # ticks of 0.1 s over 3 s
    assert due(2)  # a new run: its clock starts again
    assert not due(5) and due(12)


def test_pose_history_gives_the_pose_of_a_stamp_and_resets_when_time_goes_back():
    h = PoseHistory(max_len=10)
    assert h.latest is None and h.at(5) is None
    for i in range(5):
        h.add(10 * i, Pose2D(float(i), 0.0, 0.0))
    assert h.at(25).x == 2.0 and h.at(20).x == 2.0 and h.at(-1) is None and h.latest.x == 4.0
    h.add(5, Pose2D(9.0, 0.0, 0.0))
    assert h.at(40).x == 9.0 and h.at(4) is None


def test_yaw_from_quaternion():
    for yaw in (-3.0, -1.0, 0.0, 0.5, 3.1):
        assert yaw_from_quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)) == \
            pytest.approx(yaw)


def test_scene_shapes_delete_what_is_unknown_and_draw_the_rest():
    config = VisualizerConfig()
    empty = scene_shapes(SceneInput(pose=None), config)
    assert [s.ns for s in empty] == list(NAMESPACES) and all(not s.points for s in empty)
    pose = Pose2D(0.0, -2.0, 0.0)
    truth = GroundLine.from_slope_intercept(1.0, 0.0)
    rho, theta = line_features(0.0, -2.0, 0.0, truth)
    seen = line_from_features(pose, rho, theta)
    shapes = {s.ns: s for s in scene_shapes(SceneInput(
        pose, ((0.0, -2.1, 0.0), (0.0, -2.0, 0.0)), seen, pose, seen, seen, 0.1), config)}
    assert all(shapes[ns].points for ns in NAMESPACES)
    assert shapes[APPROACH].kind == "arrow" and shapes[TRACE].kind == "line_strip"
    for ns in (DESIRED_PATH, DETECTED_LINE, PREDICTED_LINE):
        assert all(on_line(truth, p[0], p[1]) < 1e-9 for p in shapes[ns].points)
    assert math.dist(*shapes[DESIRED_PATH].points) == pytest.approx(2 * config.path_half_length)
    assert shapes[FOOTPRINT].points[0][:2] == pytest.approx((0.4, -2.0))


def test_config_rejects_bad_values_naming_the_field():
    with pytest.raises(ValueError, match=r"arrow_length: must be in \[0.01, 100.0\]"):
        VisualizerConfig(arrow_length=0.0)
    with pytest.raises(ValueError, match="camera_height"):
        VISUALIZER_PARAMETERS.build(dict(VISUALIZER_PARAMETERS.defaults(), camera_height=0.0))


def test_docs_table_is_generated_from_the_specs():
    doc = (REPO / "docs" / "ros_interfaces.md").read_text(encoding="utf-8")
    assert VISUALIZER_PARAMETERS.markdown_table().strip() in doc


def test_paper_yaml_section_is_known_valid_and_typed_as_declared():
    import yaml

    tree = yaml.safe_load((REPO / "config" / "paper.yaml").read_text(encoding="utf-8"))
    section = dict(tree["/**/visualizer"]["ros__parameters"])
    shared = tree["/**/*"]["ros__parameters"]  # the camera mount, read by every node
    section.update({k: v for k, v in shared.items() if k in VISUALIZER_PARAMETERS})
    assert section.pop("use_sim_time") is True  # rclpy's own parameter
    VISUALIZER_PARAMETERS.validate(section)
    types = {"bool": bool, "int": int, "double": float, "string": str}
    for name, value in section.items():
        assert type(value) is types[VISUALIZER_PARAMETERS[name].type], (name, value)
