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
Rendered tape vs the camera model.

The renderer's pixel-ray geometry is written from the optical-frame definition in
sim_node/render.py; the true features come from visionpf_ros.core.geometry.camera.line_features
and the fit goes back through CameraIntrinsics.pixels_to_image_plane and
features_from_points. Agreement checks both sides.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim_node.render import FloorAppearance, FloorRenderer
from visionpf_ros.core.geometry.camera import (CameraIntrinsics, CameraMount, GroundLine,
                                               features_from_points, line_features, wrap_angle)

PAPER_CAMERA = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
PAPER_LINE = GroundLine.from_slope_intercept(1.0, 0.0, 1)
# Plain floor, no noise: the image is floor + coverage * (tape - floor) exactly.
FLOOR, TAPE = 250.0, 10.0
CLEAN = FloorAppearance(tape_intensity=TAPE, floor_intensity=FLOOR, floor_contrast=0.0,
                        noise_sigma=0.0)


def fit_tape(img: np.ndarray, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """
    Least-squares centre line of the tape in {Im}: (point, unit direction).

    From the tape's centre points per row or per column, whichever crosses it.
    """
    cov = (FLOOR - img.astype(float)) / (FLOOR - TAPE)
    cov[cov < 0.02] = 0.0
    rows, cols = np.nonzero(cov)
    along_rows = np.ptp(rows) >= np.ptp(cols)  # mostly vertical: scan each row
    weights = cov if along_rows else cov.T
    points = []
    for i, line in enumerate(weights):
        idx = np.nonzero(line)[0]
        # Only complete crossings (not clipped by the image border).
        if idx.size == 0 or idx[0] == 0 or idx[-1] == line.size - 1:
            continue
        centre = float(np.sum(idx * line[idx]) / np.sum(line[idx]))
        points.append((centre, i) if along_rows else (i, centre))
    assert len(points) > 50, "tape hardly in view"
    p_im = intrinsics.pixels_to_image_plane(np.array(points))
    mean = p_im.mean(axis=0)
    _, _, vt = np.linalg.svd(p_im - mean)
    residual = np.abs((p_im - mean) @ np.array([-vt[0][1], vt[0][0]]))
    assert residual.max() < 0.02, "rendered tape is not straight"
    return mean, vt[0]


def fitted_features(img, intrinsics, theta_true) -> tuple[float, float]:
    point, direction = fit_tape(img, intrinsics)
    rho, theta = features_from_points(point, point + direction)
    # An image cannot tell the direction of travel: orient the fit like the true line.
    if abs(wrap_angle(theta - theta_true)) > math.pi / 2:
        rho, theta = features_from_points(point, point - direction)
    return rho, theta


POSES = [(0.0, -1.0, 0.0), (0.3, -0.5, 0.4), (1.0, 0.5, 1.2), (-0.4, 0.2, -0.7), (2.0, 2.6, 2.5),
         (0.0, -2.0, 0.0)]
MOUNTS = [CameraMount(), CameraMount(height=0.8, d=0.3, phi=0.5, beta=0.4),
          CameraMount(height=1.2, d=0.2, phi=-2.0, beta=-0.9)]


@pytest.mark.parametrize("mount", MOUNTS, ids=["centred", "offset_yawed", "behind_right"])
def test_rendered_tape_has_the_true_features(mount: CameraMount) -> None:
    renderer = FloorRenderer(PAPER_CAMERA, mount, PAPER_LINE, CLEAN)
    checked = 0
    for x, y, yaw in POSES:
        rho_true, theta_true = line_features(x, y, yaw, PAPER_LINE, mount)
        # Only poses that see a good stretch of the tape.
        if abs(rho_true) > 1.2 * mount.gamma * 1.0:
            continue
        rho, theta = fitted_features(renderer.render(x, y, yaw), PAPER_CAMERA, theta_true)
        assert rho == pytest.approx(rho_true, abs=1e-4), (x, y, yaw)
        assert wrap_angle(theta - theta_true) == pytest.approx(0.0, abs=1e-4), (x, y, yaw)
        checked += 1
    assert checked >= 4


def test_distorted_camera_still_sees_the_true_line() -> None:
    cam = CameraIntrinsics(640, 480, 200.0, 205.0, 322.0, 236.0,
                           (-0.05, 0.01, 0.001, -0.0005, 0.0))
    renderer = FloorRenderer(cam, CameraMount(), PAPER_LINE, CLEAN)
    x, y, yaw = 0.3, -0.5, 0.4
    rho_true, theta_true = line_features(x, y, yaw, PAPER_LINE, CameraMount())
    img = renderer.render(x, y, yaw)
    # Curved in pixels, straight after undistortion (row centres are nearly tape centres).
    rho, theta = fitted_features(img, cam, theta_true)
    assert rho == pytest.approx(rho_true, abs=5e-3)
    assert wrap_angle(theta - theta_true) == pytest.approx(0.0, abs=5e-3)


def test_image_axes_follow_the_optical_frame() -> None:
    """Row 0 is the far-forward edge, column 0 the robot's left."""
    renderer = FloorRenderer(PAPER_CAMERA, CameraMount(), GroundLine(0.0, 0.5, 0.0), CLEAN)
    img = renderer.render(0.0, 0.0, 0.0)  # line along x, 0.5 m to the left
    dark_cols = np.nonzero(img[240] < 100)[0]
    assert dark_cols.mean() == pytest.approx(319.5 - 0.5 * 160.0, abs=0.6)
    renderer = FloorRenderer(PAPER_CAMERA, CameraMount(), GroundLine(0.75, 0.0, math.pi / 2),
                             CLEAN)
    img = renderer.render(0.0, 0.0, 0.0)  # line across, 0.75 m ahead
    dark_rows = np.nonzero(img[:, 320] < 100)[0]
    assert dark_rows.mean() == pytest.approx(239.5 - 0.75 * 160.0, abs=0.6)


def test_encodings_noise_and_determinism() -> None:
    look = FloorAppearance(noise_sigma=4.0, blur_sigma=0.8, brightness_gradient=0.2,
                           tile_size=0.5, seed=3)
    mono = FloorRenderer(PAPER_CAMERA, CameraMount(), PAPER_LINE, look)
    img = mono.render(0.2, -0.8, 0.3)
    assert img.shape == (480, 640) and img.dtype == np.uint8 and img.flags.c_contiguous
    again = FloorRenderer(PAPER_CAMERA, CameraMount(), PAPER_LINE, look).render(0.2, -0.8, 0.3)
    np.testing.assert_array_equal(img, again)  # same seed, same image
    assert not np.array_equal(img, mono.render(0.2, -0.8, 0.3))  # fresh noise per frame
    # Brightness grows to the right with a positive gradient.
    assert img[:, 600:].mean() > img[:, :40].mean() + 10
    rgb_look = FloorAppearance(tape_color_rgb=(200.0, 20.0, 20.0),
                               floor_color_rgb=(90.0, 160.0, 90.0), noise_sigma=0.0,
                               floor_contrast=0.0)
    along_x = GroundLine(0.0, 0.0, 0.0)
    rgb = FloorRenderer(PAPER_CAMERA, CameraMount(), along_x, rgb_look, "rgb8").render(0, 0, 0)
    bgr = FloorRenderer(PAPER_CAMERA, CameraMount(), along_x, rgb_look, "bgr8").render(0, 0, 0)
    assert rgb.shape == (480, 640, 3)
    np.testing.assert_array_equal(rgb[..., ::-1], bgr)
    assert tuple(rgb[240, 320]) == (200, 20, 20)  # on the tape
    assert tuple(rgb[240, 10]) == (90, 160, 90)  # floor


def test_noise_has_the_requested_sigma() -> None:
    look = FloorAppearance(noise_sigma=5.0, floor_contrast=0.0, floor_intensity=128.0)
    far = GroundLine(0.0, 5.0, 0.0)  # out of view
    img = FloorRenderer(PAPER_CAMERA, CameraMount(), far, look).render(0, 0, 0)
    assert img.astype(float).std() == pytest.approx(5.0, rel=0.05)
    assert img.astype(float).mean() == pytest.approx(128.0, abs=0.3)


def test_bad_arguments_are_rejected() -> None:
    with pytest.raises(ValueError, match="encoding must be one of"):
        FloorRenderer(PAPER_CAMERA, CameraMount(), PAPER_LINE, encoding="yuv422")
    with pytest.raises(ValueError, match="tape_width"):
        FloorAppearance(tape_width=0.0)
    with pytest.raises(ValueError, match="floor_intensity"):
        FloorAppearance(floor_intensity=300.0)
    renderer = FloorRenderer(PAPER_CAMERA, CameraMount(), PAPER_LINE, CLEAN)
    with pytest.raises(ValueError, match="x must be finite"):
        renderer.render(float("nan"), 0.0, 0.0)
