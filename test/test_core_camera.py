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

"""Camera model: pixels <-> image plane, features of projected lines, validation."""
import math

import numpy as np
import pytest

from visionpf_ros.core.geometry.camera import (CameraIntrinsics, CameraMount, GroundLine,
                                               features_from_points, ground_to_image_plane,
                                               line_features)

PAPER = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)


def test_from_fov_gives_the_paper_camera():
    cam = CameraIntrinsics.from_fov(640, 480, 2 * math.atan(2.0))
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == pytest.approx((160.0, 160.0, 319.5, 239.5))


def test_image_plane_axes_follow_the_optical_frame():
    """Row 0 looks forward, column 0 looks left (optical x = -body y, y = -body x)."""
    forward = PAPER.pixels_to_image_plane([[319.5, 0.0]])[0]
    left = PAPER.pixels_to_image_plane([[0.0, 239.5]])[0]
    assert forward[0] > 0 and forward[1] == pytest.approx(0.0)
    assert left[1] > 0 and left[0] == pytest.approx(0.0)


@pytest.mark.parametrize("dist", [(), (-0.2, 0.05, 0.001, -0.002, 0.0)])
def test_pixel_round_trip(dist):
    cam = CameraIntrinsics(640, 480, 300.0, 310.0, 322.0, 241.0, dist)
    rng = np.random.default_rng(1)
    p_im = rng.uniform(-0.6, 0.6, size=(200, 2))
    back = cam.pixels_to_image_plane(cam.image_plane_to_pixels(p_im))
    np.testing.assert_allclose(back, p_im, atol=1e-6)


def test_features_of_projected_ground_line_match_line_features():
    rng = np.random.default_rng(2)
    for _ in range(100):
        line = GroundLine(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi))
        x, y, yaw = rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi)
        mount = CameraMount(height=rng.uniform(0.5, 2))
        # two ground points on the line, expressed in the (centred) mounting frame
        pts = np.array([[line.x0, line.y0], [line.x0, line.y0] + line.direction])
        rel = pts - [x, y]
        c, s = math.cos(yaw), math.sin(yaw)
        body = rel @ np.array([[c, -s], [s, c]])
        p_im = ground_to_image_plane(body, mount)
        rho, theta = features_from_points(p_im[0], p_im[1])
        expected = line_features(x, y, yaw, line, mount)
        assert rho == pytest.approx(expected[0], abs=1e-9)
        assert math.cos(theta - expected[1]) == pytest.approx(1.0, abs=1e-12)


def test_camera_info_conversion():
    k = [160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0]
    assert CameraIntrinsics.from_camera_info(640, 480, k) == PAPER
    with pytest.raises(ValueError, match="K must have 9"):
        CameraIntrinsics.from_camera_info(640, 480, k[:8])


@pytest.mark.parametrize("kwargs, reason", [
    (dict(width=0), "image size must be positive"), (dict(fx=0.0), "fx must be > 0"),
    (dict(fy=-1.0), "fy must be > 0"), (dict(cx=math.nan), "cx must be finite"),
    (dict(distortion=(math.inf,)), r"distortion\[0\] must be finite")])
def test_bad_intrinsics_are_rejected(kwargs, reason):
    args = dict(width=640, height=480, fx=160.0, fy=160.0, cx=319.5, cy=239.5)
    args.update(kwargs)
    with pytest.raises(ValueError, match=reason):
        CameraIntrinsics(**args)


def test_bad_geometry_is_rejected():
    with pytest.raises(ValueError, match="height must be > 0"):
        CameraMount(height=0.0)
    with pytest.raises(ValueError, match="d must be >= 0"):
        CameraMount(d=-0.1)
    with pytest.raises(ValueError, match="a must be finite"):
        GroundLine.from_slope_intercept(math.nan, 0.0)
    with pytest.raises(ValueError, match="direction must be"):
        GroundLine.from_slope_intercept(1.0, 0.0, direction=0)
    with pytest.raises(ValueError, match="y must be finite"):
        line_features(0.0, math.inf, 0.0, GroundLine(0, 0, 0))
    with pytest.raises(ValueError, match="two distinct finite points"):
        features_from_points([0, 0], [0, 0])
