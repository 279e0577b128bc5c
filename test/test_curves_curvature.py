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

"""Image-plane curvature from rendered tape (core/curvature.py) against the true features."""
import math

import numpy as np
import pytest

from sim_node.render import FloorAppearance, FloorRenderer
from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, GroundLine, wrap_angle
from visionpf_ros.core.vision.curvature import (CURVATURE_PARAMETERS, CurvatureConfig,
                                                CurveEstimator, circle_to_features,
                                                distance_jacobian, signed_distances)
from visionpf_ros.core.geometry.path import Path

CAMERA = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)


def render(path, pose, camera=CAMERA, look=FloorAppearance()):
    return FloorRenderer(camera, CameraMount(), GroundLine(0, 0, 0), look, "mono8",
                         path).render(*pose)


def pose_near(path, rng, offset=0.15, heading=0.3):
    s = rng.uniform(0, path.length)
    x, y = path.points(np.array([s]))
    p = path.nearest(float(x[0]), float(y[0]))
    n = (-math.sin(p.heading), math.cos(p.heading))
    d = rng.uniform(-offset, offset)
    return (p.x + d * n[0], p.y + d * n[1], p.heading + rng.uniform(-heading, heading))


@pytest.mark.parametrize("radius", [0.5, 1.0, 2.0, 5.0])
def test_curvature_of_rendered_arcs_within_5_percent(radius):
    rng = np.random.default_rng(int(radius * 10))
    errors = []
    for k in range(4):
        path = Path.arc(0.0, 0.0, radius, 0.0, 2 * math.pi * (1 if k % 2 else -1))
        pose = pose_near(path, rng)
        estimator = CurveEstimator(CurvatureConfig(forward_direction=0.0))
        m = estimator.process(render(path, pose), CAMERA)
        rho, theta, kappa, _ = path.features(*pose)
        assert m.valid, m.reason
        assert m.rho == pytest.approx(rho, abs=3e-3)          # 3 mm at h = 1 m
        assert wrap_angle(m.theta - theta) == pytest.approx(0.0, abs=0.01)
        assert m.confidence > 0.8
        assert np.all(np.isfinite(m.covariance)) and np.all(np.diag(m.covariance) > 0)
        errors.append(abs(m.kappa - kappa) / abs(kappa))
    assert np.median(errors) <= 0.05 and max(errors) < 0.1


def test_a_straight_tape_has_zero_curvature():
    path = Path.from_waypoints([-10, 0, 10, 0], 0.0, closed=False)
    m = CurveEstimator().process(render(path, (0.0, -0.2, 0.3)), CAMERA)
    assert m.valid
    assert abs(m.kappa) < 0.02
    assert m.rho == pytest.approx(0.2, abs=2e-3) and m.theta == pytest.approx(-0.3, abs=5e-3)


@pytest.mark.slow
def test_a_tight_bend_leaving_a_narrow_frame():
    """A 0.5 m bend seen through a 1.5 m x 1 m view: only part of the arc is in the image."""
    narrow = CameraIntrinsics(320, 240, 160.0, 160.0, 159.5, 119.5)
    path = Path.arc(0.0, 0.0, 0.5)
    pose = (0.55, 0.0, math.pi / 2)
    m = CurveEstimator().process(render(path, pose, narrow), narrow)
    rho, theta, kappa, _ = path.features(*pose)
    assert m.valid, m.reason
    assert m.kappa == pytest.approx(kappa, rel=0.05)
    assert m.rho == pytest.approx(rho, abs=3e-3)


def test_the_path_end_before_the_camera_is_no_line():
    path = Path.from_waypoints([-3, 0, 0, 0], 0.0, closed=False)
    est = CurveEstimator()
    ahead = est.process(render(path, (-0.5, 0.05, 0.0)), CAMERA)   # the end 0.5 m ahead
    assert ahead.valid and not ahead.path_end
    past = est.process(render(path, (0.3, 0.05, 0.0)), CAMERA)     # 0.3 m past the end
    assert not past.valid and past.path_end
    assert "path end" in past.reason


def test_direction_of_travel_and_the_sign_of_the_curvature():
    """The circle at (1, 0) seen by a robot heading -y: forwards it is a right turn."""
    path, pose = Path.arc(0.0, 0.0, 1.0), (1.0, 0.0, -math.pi / 2)
    forwards = CurveEstimator().process(render(path, pose), CAMERA)
    assert forwards.kappa == pytest.approx(-1.0, rel=0.05)
    assert forwards.theta == pytest.approx(0.0, abs=0.02)
    est = CurveEstimator(CurvatureConfig(forward_direction=math.pi))  # travelling backwards
    m = est.process(render(path, pose), CAMERA)
    assert m.valid and m.kappa == pytest.approx(1.0, rel=0.05)  # a left turn that way
    assert wrap_angle(m.theta - math.pi) == pytest.approx(0.0, abs=0.02)
    assert m.rho == pytest.approx(-forwards.rho, abs=1e-9)
    m2 = est.process(render(path, (1.0, -0.02, -math.pi / 2 + 0.02)), CAMERA)
    assert abs(wrap_angle(m2.theta - m.theta)) < 0.1  # the same direction: no flip by pi


def test_no_tape_is_no_line():
    m = CurveEstimator().process(np.full((480, 640), 170, np.uint8), CAMERA)
    assert not m.valid and m.confidence == 0.0 and m.reason == "no tape component"


def test_distances_and_jacobian():
    rng = np.random.default_rng(3)
    for _ in range(50):
        rho, theta, kappa = rng.uniform(-0.5, 0.5), rng.uniform(-3, 3), rng.uniform(-1.5, 1.5)
        px, py = rng.uniform(-0.5, 0.5, 20), rng.uniform(-0.5, 0.5, 20)
        d, jac = distance_jacobian(px, py, rho, theta, kappa)
        # the exact distance to the circle, with its centre (rho + 1/kappa) n
        n = np.array([-math.sin(theta), math.cos(theta)])
        centre = (rho + 1.0 / kappa) * n
        exact = np.sign(kappa) * (1.0 / abs(kappa) - np.hypot(px - centre[0], py - centre[1]))
        np.testing.assert_allclose(d, exact, atol=1e-9)
        for j in range(3):
            step = np.zeros(3)
            step[j] = 1e-6
            fd = (signed_distances(px, py, *(np.array([rho, theta, kappa]) + step))
                  - signed_distances(px, py, *(np.array([rho, theta, kappa]) - step))) / 2e-6
            np.testing.assert_allclose(jac[:, j], fd, atol=1e-6)


def test_circle_to_features_picks_the_hinted_direction():
    rho, theta, kappa = circle_to_features(0.0, 1.0, 0.8, 0.0)  # centre ahead-left... on y
    assert (rho, theta, kappa) == pytest.approx((0.2, 0.0, 1.25))
    rho, theta, kappa = circle_to_features(0.0, 1.0, 0.8, math.pi)
    assert (rho, wrap_angle(theta - math.pi), kappa) == pytest.approx((-0.2, 0.0, -1.25))


def test_parameters_are_checked_naming_the_field():
    with pytest.raises(ValueError, match="window"):
        CURVATURE_PARAMETERS.build({"curvature_window": 0.0})
    assert not CURVATURE_PARAMETERS.build().enabled


@pytest.mark.parametrize("heading", np.linspace(-math.pi, math.pi, 7, endpoint=False))
def test_straight_tape_keeps_the_direction_of_travel(heading):
    """Never the opposite orientation of the same curve (the fit may cross kappa = 0)."""
    path = Path.from_waypoints([-10 * math.cos(heading), -10 * math.sin(heading),
                                10 * math.cos(heading), 10 * math.sin(heading)], 0.0, False)
    rng = np.random.default_rng(7)
    renderer = FloorRenderer(CAMERA, CameraMount(), GroundLine(0, 0, 0), FloorAppearance(),
                             "mono8", path)
    for _ in range(3):
        pose = (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi))
        rho, theta, _, _ = path.features(*pose)
        est = CurveEstimator(CurvatureConfig(forward_direction=theta + rng.uniform(-1.2, 1.2)))
        m = est.process(renderer.render(*pose), CAMERA)
        assert m.valid
        assert abs(wrap_angle(m.theta - theta)) < 0.01 and m.rho == pytest.approx(rho, abs=3e-3)


def test_docs_table_of_the_curvature_parameters_is_the_generated_one():
    from pathlib import Path as FilePath
    text = (FilePath(__file__).resolve().parents[1] / "docs" / "curved_paths.md").read_text()
    assert CURVATURE_PARAMETERS.markdown_table() in text, \
        "regenerate docs/curved_paths.md's table: CURVATURE_PARAMETERS.markdown_table()"
