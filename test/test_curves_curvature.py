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
curve_features from rendered tape (the floor pipeline's centreline) against the true features.

Through :class:`FeaturePipeline` with ``curvature_enabled``, as the node and the sweep's core
fidelity read a frame: (rho, theta, kappa) of the tangent at the reference point, its covariance,
the path's end, the direction of travel and the sign of the curvature.
"""
import math

import numpy as np
import pytest

from sim_node.render import FloorAppearance, FloorRenderer
from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, GroundLine, wrap_angle
from visionpf_ros.core.geometry.path import Path
from visionpf_ros.core.vision.feature_pipeline import NODE_PARAMETERS, FeaturePipeline
from visionpf_ros.core.vision.settings import CURVE_PARAMETERS

CAMERA = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)


def finding(reason: str):
    """Mark a check the floor pipeline fails today (issue 28): it must start to pass."""
    return pytest.mark.xfail(strict=True, reason=f"floor pipeline finding (issue 28): {reason}")


def render(path, pose, camera=CAMERA, look=FloorAppearance()):
    return FloorRenderer(camera, CameraMount(), GroundLine(0, 0, 0), look, "mono8",
                         path).render(*pose)


def pipeline(forward: float = 0.0, camera: CameraIntrinsics = CAMERA) -> FeaturePipeline:
    p = FeaturePipeline(NODE_PARAMETERS.build({"curvature_enabled": True,
                                               "forward_direction": wrap_angle(forward)}))
    p.prepare(camera)
    return p


def curve_of(p: FeaturePipeline, image, camera=CAMERA, stamp: float = 0.0):
    """Measure a frame; return its curve_features' measurement."""
    p.line(image, camera, stamp)
    return p.curve()


def pose_near(path, rng, offset=0.15, heading=0.3):
    s = rng.uniform(0, path.length)
    x, y = path.points(np.array([s]))
    p = path.nearest(float(x[0]), float(y[0]))
    n = (-math.sin(p.heading), math.cos(p.heading))
    d = rng.uniform(-offset, offset)
    return (p.x + d * n[0], p.y + d * n[1], p.heading + rng.uniform(-heading, heading))


@pytest.mark.parametrize("radius, why", [
    (0.5, "no line on a 0.5 m circle seen whole"),
    (1.0, "no line on a 1 m circle seen whole (confidence 0.04-0.21)"),
    (2.0, ""),    # was a finding: kappa 1-16 % off (a bend behind the reference refused)
    (5.0, "")])   # was a finding: kappa 0, rho 5-8 cm off (the chord's)
def test_curvature_of_rendered_arcs_within_5_percent(radius, why, request):
    if why:
        request.applymarker(finding(why))
    rng = np.random.default_rng(int(radius * 10))
    errors = []
    for k in range(4):
        path = Path.arc(0.0, 0.0, radius, 0.0, 2 * math.pi * (1 if k % 2 else -1))
        pose = pose_near(path, rng)
        rho, theta, kappa, _ = path.features(*pose)
        m = curve_of(pipeline(theta), render(path, pose))
        assert m.valid, m.reason
        assert m.rho == pytest.approx(rho, abs=3e-3)          # 3 mm at h = 1 m
        assert wrap_angle(m.theta - theta) == pytest.approx(0.0, abs=0.01)
        assert m.confidence > 0.8
        assert np.all(np.isfinite(m.covariance)) and np.all(np.diag(m.covariance) > 0)
        errors.append(abs(m.kappa - kappa) / abs(kappa))
    assert np.median(errors) <= 0.05 and max(errors) < 0.1, errors


def test_a_straight_tape_has_zero_curvature():
    path = Path.from_waypoints([-10, 0, 10, 0], 0.0, closed=False)
    m = curve_of(pipeline(), render(path, (0.0, -0.2, 0.3)))
    assert m.valid
    assert abs(m.kappa) < 0.02
    assert m.rho == pytest.approx(0.2, abs=2e-3) and m.theta == pytest.approx(-0.3, abs=5e-3)


@pytest.mark.slow
@finding("no line on a 0.5 m bend leaving a 320x240 view")
def test_a_tight_bend_leaving_a_narrow_frame():
    """A 0.5 m bend seen through a 2 m x 1.5 m view: only part of the arc is in the image."""
    narrow = CameraIntrinsics(320, 240, 160.0, 160.0, 159.5, 119.5)
    path = Path.arc(0.0, 0.0, 0.5)
    pose = (0.55, 0.0, math.pi / 2)
    rho, theta, kappa, _ = path.features(*pose)
    m = curve_of(pipeline(theta, narrow), render(path, pose, narrow), narrow)
    assert m.valid, m.reason
    assert m.kappa == pytest.approx(kappa, rel=0.05)
    assert m.rho == pytest.approx(rho, abs=3e-3)


def test_the_path_end_before_the_camera_is_no_line():
    path = Path.from_waypoints([-3, 0, 0, 0], 0.0, closed=False)
    p = pipeline()
    ahead = curve_of(p, render(path, (-0.5, 0.05, 0.0)))   # the end 0.5 m ahead
    assert ahead.valid and not ahead.path_end
    past = curve_of(p, render(path, (0.3, 0.05, 0.0)), stamp=0.1)   # 0.3 m past the end
    assert not past.valid and past.path_end
    assert "ends before the reference point" in past.reason


def test_tape_end_is_the_arc_length_to_the_visible_end():
    path = Path.from_waypoints([-3, 0, 0, 0], 0.0, closed=False)
    p = pipeline()
    curve_of(p, render(path, (-0.5, 0.05, 0.0)))   # the end 0.5 m ahead
    end, visible = p.tape_end()
    assert end == pytest.approx(0.5, abs=0.05) and visible == pytest.approx(end, abs=1e-9)
    curve_of(p, np.full((480, 640), 170, np.uint8), stamp=0.1)
    assert math.isnan(p.tape_end()[0])   # no tape


def test_tape_end_is_within_3_cm():
    path = Path.from_waypoints([-3, 0, 0, 0], 0.0, closed=False)
    p = pipeline()
    curve_of(p, render(path, (-0.5, 0.05, 0.0)))
    assert p.tape_end()[0] == pytest.approx(0.5, abs=0.03)


@finding("no line on the 1 m circle seen whole (confidence 0.36)")
def test_direction_of_travel_and_the_sign_of_the_curvature():
    """The circle at (1, 0) seen by a robot heading -y: forwards it is a right turn."""
    path, pose = Path.arc(0.0, 0.0, 1.0), (1.0, 0.0, -math.pi / 2)
    forwards = curve_of(pipeline(), render(path, pose))
    assert forwards.kappa == pytest.approx(-1.0, rel=0.05)
    assert forwards.theta == pytest.approx(0.0, abs=0.02)
    backwards = pipeline(math.pi)  # travelling backwards
    m = curve_of(backwards, render(path, pose))
    assert m.valid and m.kappa == pytest.approx(1.0, rel=0.05)  # a left turn that way
    assert wrap_angle(m.theta - math.pi) == pytest.approx(0.0, abs=0.02)
    assert m.rho == pytest.approx(-forwards.rho, abs=1e-3)
    m2 = curve_of(backwards, render(path, (1.0, -0.02, -math.pi / 2 + 0.02)), stamp=0.1)
    assert abs(wrap_angle(m2.theta - m.theta)) < 0.1  # the same direction: no flip by pi


def test_no_tape_is_no_line():
    m = curve_of(pipeline(), np.full((480, 640), 170, np.uint8))
    assert not m.valid and m.confidence == 0.0 and m.reason == "no line"


def test_parameters_are_checked_naming_the_field():
    with pytest.raises(ValueError, match="window"):
        CURVE_PARAMETERS.build({"curvature_window": 0.0})
    assert not CURVE_PARAMETERS.build().enabled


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
        m = curve_of(pipeline(theta + rng.uniform(-1.2, 1.2)), renderer.render(*pose))
        assert m.valid
        assert abs(wrap_angle(m.theta - theta)) < 0.01 and m.rho == pytest.approx(rho, abs=3e-3)


def test_docs_table_of_the_curvature_parameters_is_the_generated_one():
    from pathlib import Path as FilePath
    text = (FilePath(__file__).resolve().parents[1] / "docs" / "curved_paths.md").read_text()
    assert CURVE_PARAMETERS.markdown_table() in text, \
        "regenerate docs/curved_paths.md's table: settings.CURVE_PARAMETERS.markdown_table()"
