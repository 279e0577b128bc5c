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
The floor pipeline's stages by what they do: the floor view, the centre-line features, the facade.

Floor view: the view of any mount shows the floor point its coordinates name (downward =
the image itself; tilted and distorted through the remap), and a view too narrow for the
tape is reported. Centre line: exact features of lines and arcs seen from a forward camera,
a bounded curvature, a covariance that is not over-confident, the tape's end. Facade: the
tape found without being told its width, the virtual camera's features of a tilted camera
(rendered by the simulator), no direction jump beyond max_jump_theta until the timeout.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from _detector_helpers import PX_PER_UNIT, angle_error, pose_for_features, render, true_features
from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.geometry.mount import CameraExtrinsics, GroundProjection
from visionpf_ros.core.vision.centreline import centreline_features
from visionpf_ros.core.vision.detector import FloorMount, LineDetector
from visionpf_ros.core.vision.floor_view import plan_floor
from visionpf_ros.core.line_detection import DetectorConfig

REPO = Path(__file__).resolve().parent.parent
PAPER = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
TURTLE_F = 532.5694343521658
TURTLE = CameraIntrinsics(640, 480, TURTLE_F, TURTLE_F, 319.5, 239.5)
TILTED = CameraExtrinsics(0.1, 0.0, 0.15, 0.0, math.radians(40.0), 0.0)


def floor_ramp(proj: GroundProjection) -> np.ndarray:
    """Return the camera's image of a floor whose grey level is 100 + 200 x [m] (clipped)."""
    x, _, hits = proj.pixel_ground_points()
    return np.where(hits, np.clip(100.0 + 200.0 * x, 0, 255), 0).astype(np.uint8)


# ---------------------------------------------------------------------------- the floor view
def test_a_downward_undistorted_camera_is_its_own_view() -> None:
    plan = plan_floor(PAPER, CameraExtrinsics(z=1.0), None, 0.05)
    image = np.arange(480 * 640, dtype=np.uint32).reshape(480, 640).astype(np.uint8)
    view = plan.view(image)
    assert plan.is_identity and view.image is image
    assert plan.metres_per_px == pytest.approx(1.0 / 160.0) and plan.gamma == 1.0
    # the principal point is the floor under the optical centre; image up is forward
    assert view.to_floor([[319.5, 239.5]]) == pytest.approx(np.zeros((1, 2)))
    assert view.to_floor([[319.5, 0.0]])[0, 0] > 0 and view.to_floor([[0.0, 239.5]])[0, 1] > 0


@pytest.mark.parametrize("intrinsics, extrinsics, virtual", [
    (TURTLE, TILTED, 1.0),
    (CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5, (-0.2, 0.03, 0.001, -0.001, 0.0)),
     CameraExtrinsics(z=1.0), None),
    (PAPER, CameraExtrinsics(0.3, -0.1, 0.8, 0.0, math.pi / 2, 0.4), 1.0),
])
def test_the_view_shows_the_floor_point_its_coordinates_name(intrinsics, extrinsics,
                                                             virtual) -> None:
    proj = GroundProjection(extrinsics, intrinsics)
    plan = plan_floor(intrinsics, extrinsics, virtual, 0.05)
    view = plan.view(floor_ramp(proj))
    rows, cols = np.nonzero(plan.valid)
    pick = np.linspace(0, len(rows) - 1, 400).astype(int)
    uv = np.column_stack((cols[pick], rows[pick])).astype(float)
    floor = view.to_floor(uv)
    if virtual is None:  # the camera's own floor frame: rotate/shift into base_link
        c, s = math.cos(extrinsics.yaw), math.sin(extrinsics.yaw)
        floor = floor @ np.array([[c, s], [-s, c]]) + [extrinsics.x, extrinsics.y]
    expected = np.clip(100.0 + 200.0 * floor[:, 0], 0, 255)
    seen = view.image[rows[pick], cols[pick]].astype(float)
    inner = (expected > 2) & (expected < 253)
    assert not plan.is_identity
    assert np.median(np.abs(seen - expected)[inner]) < 1.5
    assert plan.shape[0] * plan.shape[1] <= intrinsics.width * intrinsics.height


def test_a_view_too_narrow_for_the_tape_is_reported_with_the_floor_it_sees() -> None:
    narrow = CameraIntrinsics(640, 480, 1000.0, 1000.0, 319.5, 239.5)  # 35 deg across
    low = CameraExtrinsics(0.0, 0.0, 0.10, 0.0, math.radians(55.0), 0.0)
    plan = plan_floor(narrow, low, 1.0, 0.05)
    problem = plan.tape_problem(0.05)
    assert "0.050 m tape" in problem and f"{plan.across_m:.3f} m of floor" in problem
    assert plan.across_m < 0.15
    assert plan.tape_problem(0.019) == ""
    assert plan_floor(TURTLE, TILTED, 1.0, 0.05).tape_problem(0.05) == ""


def test_a_mount_looking_up_is_refused_with_a_reason() -> None:
    with pytest.raises(ValueError, match="looks up or level"):
        plan_floor(TURTLE, CameraExtrinsics(0.0, 0.0, 0.3, 0.0, -0.2, 0.0), 1.0, 0.05)


# --------------------------------------------------------------------- the centre line's fit
def arc(radius: float, start: float, stop: float, centre=(0.0, 0.0), n: int = 60) -> np.ndarray:
    """Return points along a circle (counter-clockwise for radius > 0) between two angles."""
    a = np.linspace(start, stop, n)
    return np.column_stack((centre[0] + abs(radius) * np.cos(a),
                            centre[1] + abs(radius) * np.sin(a)))


def test_a_straight_tape_gives_its_line_and_no_end() -> None:
    x = np.linspace(-1.0, 1.0, 80)
    f = centreline_features(np.column_stack((x, 0.3 + 0.2 * x)), 0.5, 0.05, False, 0.8, 0.005)
    theta = math.atan(0.2)
    assert f.theta == pytest.approx(theta, abs=1e-9)
    assert f.rho == pytest.approx(0.5 * 0.3 * math.cos(theta), abs=1e-9)  # gamma x distance
    assert f.kappa == pytest.approx(0.0, abs=1e-9) and math.isinf(f.end_distance_m)


def test_an_arc_seen_ahead_gives_the_tangent_at_the_robot_and_its_curvature() -> None:
    # a left turn of radius 1 m through (0, 0.04): the view sees only 0.17-0.63 m ahead
    points = arc(1.0, -math.pi / 2 + 0.17, -math.pi / 2 + 0.63, centre=(0.0, 1.04))
    f = centreline_features(points, 1.0, 0.05, True, 0.8, 0.001)
    assert f.rho == pytest.approx(0.04, abs=1e-6) and f.theta == pytest.approx(0.0, abs=1e-6)
    assert f.kappa == pytest.approx(1.0, rel=1e-4)
    assert f.reference_m == pytest.approx((0.0, 0.04), abs=1e-6)
    assert f.end_distance_m == pytest.approx(0.63, abs=0.01)   # arc length from the robot
    assert f.visible_length_m == pytest.approx(0.46, abs=0.01)
    # a virtual camera 2 m up: image-plane rho halves, curvature doubles
    g = centreline_features(points, 0.5, 0.05, True, 0.8, 0.001)
    assert g.rho == pytest.approx(0.02, abs=1e-6) and g.kappa == pytest.approx(2.0, rel=1e-4)


def test_curvature_is_bounded_by_what_the_span_can_show() -> None:
    rng = np.random.default_rng(3)
    x = np.linspace(0.2, 0.3, 30)
    zigzag = np.column_stack((x, 0.01 * rng.standard_normal(30)))
    f = centreline_features(zigzag, 1.0, 0.005, False, 0.8, 0.001)
    assert abs(f.kappa) <= math.pi / 0.1 + 1e-9
    short = centreline_features(np.array([[0.2, 0.0], [0.21, 0.001], [0.22, 0.0]]), 1.0, 0.05,
                                False, 0.8, 0.001)
    assert short.kappa == 0.0 and short.covariance[2, 2] > 1.0  # a bend it cannot see


def test_the_covariance_is_not_over_confident() -> None:
    rng = np.random.default_rng(7)
    clean = arc(1.5, -math.pi / 2 + 0.1, -math.pi / 2 + 0.5, centre=(0.0, 1.5), n=40)
    noise = 0.002
    fits = [centreline_features(clean + rng.normal(0.0, noise, clean.shape), 1.0, 0.05, False,
                                0.8, 0.001) for _ in range(200)]
    values = np.array([(f.rho, f.theta, f.kappa) for f in fits])
    predicted = np.sqrt(np.median([np.diag(f.covariance) for f in fits], axis=0))
    assert np.all(predicted >= 0.7 * values.std(axis=0))
    assert abs(values[:, 2].mean() - 1.0 / 1.5) < 3 * values[:, 2].std() / math.sqrt(200) + 0.02


# ------------------------------------------------------------------------------- the facade
def test_the_tape_is_found_without_being_told_its_width() -> None:
    pose = pose_for_features(0.3, 0.4)
    rho, theta = true_features(*pose)
    for told in (0.05, 0.02, 0.15):  # the truth, and priors 2.5x off both ways
        detector = LineDetector(DetectorConfig(tape_width_m=told))
        m = detector.process(render(*pose, "moderate"), PAPER, 1.0)
        assert m.found, (told, m.reason)
        assert abs(m.rho - rho) * PX_PER_UNIT < 1.0 and angle_error(m.theta, theta) < 0.01


def test_the_direction_never_jumps_more_than_max_jump_theta_until_the_timeout() -> None:
    config = DetectorConfig(max_jump_theta=0.5, continuity_timeout=1.0)
    detector = LineDetector(config)
    first = detector.process(render(*pose_for_features(0.1, 0.0), "default"), PAPER, 1.0)
    assert first.found and abs(first.theta) < 0.02
    turned = render(*pose_for_features(0.1, 1.2), "default")  # 69 deg further at once
    jumped = detector.process(turned, PAPER, 1.1)
    assert not jumped.found and "jumps" in jumped.reason
    later = detector.process(turned, PAPER, 2.5)  # after continuity_timeout: a new start
    assert later.found and later.theta == pytest.approx(1.2, abs=0.02)


def tilted_sim_values() -> dict:
    with open(REPO / "config" / "tilted.yaml") as f:
        document = yaml.safe_load(f)
    return {**document["/**/*"]["ros__parameters"],
            **document["/**/sim_node"]["ros__parameters"]}


@pytest.mark.parametrize("offset, heading", [(0.0, 0.0), (0.05, -0.2), (-0.08, 0.2)])
def test_a_tilted_camera_gives_the_virtual_cameras_features(offset, heading) -> None:
    from sim_node import closed_loop
    from sim_node.simulation import Simulation

    values = tilted_sim_values()
    # the line y = x; a pose `offset` to its right, heading `heading` off its direction
    s = 0.5
    x = s * math.cos(math.pi / 4) + offset * math.sin(math.pi / 4)
    y = s * math.sin(math.pi / 4) - offset * math.cos(math.pi / 4)
    values.update(start_x=x, start_y=y, start_yaw=math.pi / 4 - heading, noise_sigma=3.0)
    sim = Simulation(closed_loop.sim_config(values))
    sensors = sim.sensors()
    true_rho, true_theta = sensors.features
    mount = FloorMount(TILTED, 1.0)
    detector = LineDetector(DetectorConfig(camera_height=0.15), mount)
    assert detector.prepare(TURTLE) == ""
    m = detector.process(sensors.image, TURTLE, 1.0)
    assert m.found, m.reason
    # the tangent is extrapolated 0.2 m back from the view to the robot's centre
    assert abs(m.rho - true_rho) < 0.02 and angle_error(m.theta, true_theta) < 0.1
    curve = detector.last_curve
    assert (curve.rho, curve.theta) == (m.rho, m.theta) and abs(curve.kappa) < 0.5
    assert math.isinf(curve.end_distance_m) and curve.visible_length_m > 0.3


def test_roi_limits_the_search_to_its_pixels() -> None:
    pose = pose_for_features(0.0, 0.0)  # a tape up the middle of the image
    config = DetectorConfig(roi=(0, 0, 200, 0))  # the left 200 columns only
    m = LineDetector(config).process(render(*pose, "default"), PAPER, 1.0)
    assert not m.found
    full = LineDetector(dataclasses.replace(config, roi=(0, 0, 0, 0)))
    assert full.process(render(*pose, "default"), PAPER, 1.0).found


def test_docs_table_of_the_node_parameters_is_generated_from_their_specs() -> None:
    from visionpf_ros.core.vision.settings import NODE_PARAMETERS

    text = (REPO / "docs" / "line_detector.md").read_text()
    assert NODE_PARAMETERS.markdown_table() in text, \
        "regenerate docs/line_detector.md's table: settings.NODE_PARAMETERS.markdown_table()"


def test_retired_parameters_are_accepted_without_an_effect_and_named_once() -> None:
    from visionpf_ros.core.vision.feature_pipeline import NODE_PARAMETERS, FeaturePipeline

    old = {"downsample": 2, "line_filter": True, "ground_method": "points"}
    pipeline = FeaturePipeline(NODE_PARAMETERS.build({**old, "detector_pipeline": "floor"}))
    assert all(name in pipeline.notice for name in old) and "no effect" in pipeline.notice
    assert "min_confidence" not in pipeline.notice
    assert FeaturePipeline(NODE_PARAMETERS.build({"detector_pipeline": "floor"})).notice == ""
    # a retired value reads the frame exactly as without it
    frame = render(*pose_for_features(0.05, 0.1), "default")
    plain = FeaturePipeline(NODE_PARAMETERS.build())
    for p in (pipeline, plain):
        p.prepare(PAPER)
    a, b = pipeline.line(frame, PAPER, 1.0), plain.line(frame, PAPER, 1.0)
    assert a.found and (a.rho, a.theta, a.confidence) == (b.rho, b.theta, b.confidence)


def test_the_legacy_pipeline_is_refused_with_what_to_do() -> None:
    from visionpf_ros.core.parameters import ParameterError
    from visionpf_ros.core.vision.settings import NODE_PARAMETERS

    with pytest.raises(ParameterError, match="detector_pipeline: legacy: the legacy detectors "
                       "were removed .*delete the line"):
        NODE_PARAMETERS.build({"detector_pipeline": "legacy"})
