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

"""Rigid camera mounts: homography round trips, the downward special case, the virtual camera."""
from __future__ import annotations

import math

import numpy as np
import pytest

from visionpf_ros.core.geometry.camera import (CameraIntrinsics, CameraMount, GroundLine,
                                               ground_to_image_plane, line_features, wrap_angle)
from visionpf_ros.core.control.interaction import feature_rates
from visionpf_ros.core.geometry.mount import (CameraExtrinsics, GroundProjection, VirtualCamera,
                                              rotation_rpy)

PAPER = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
TILTED = CameraExtrinsics(0.1, 0.0, 0.15, 0.0, math.radians(40.0), 0.0)
TILTED_CAMERA = CameraIntrinsics.from_fov(640, 480, math.radians(62.0))


def random_mount(rng: np.random.Generator) -> CameraExtrinsics:
    return CameraExtrinsics(rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2),
                            rng.uniform(0.05, 2.0), rng.uniform(-0.3, 0.3),
                            rng.uniform(math.radians(15.0), math.radians(90.0)),
                            rng.uniform(-0.5, 0.5))


def random_camera(rng: np.random.Generator) -> CameraIntrinsics:
    base = CameraIntrinsics.from_fov(640, 480, rng.uniform(0.6, 1.6))
    dist = tuple(rng.uniform(-0.05, 0.05, 5) * (1, 0.2, 0.02, 0.02, 0.0))
    return CameraIntrinsics(640, 480, base.fx, base.fy * rng.uniform(0.98, 1.02),
                            base.cx + rng.uniform(-5, 5), base.cy + rng.uniform(-5, 5), dist)


def test_rotation_is_proper_and_pitch_looks_down() -> None:
    r = rotation_rpy(0.3, -0.2, 1.1)
    assert np.allclose(r @ r.T, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0)
    assert np.allclose(CameraExtrinsics(pitch=math.radians(40)).optical_axis,
                       (math.cos(math.radians(40)), 0.0, -math.sin(math.radians(40))))
    assert np.allclose(CameraExtrinsics().optical_axis, (0.0, 0.0, -1.0), atol=1e-15)


def test_ground_image_ground_round_trip_on_random_mounts() -> None:
    rng = np.random.default_rng(11)
    worst_px, worst_m = 0.0, 0.0
    for _ in range(200):
        proj = GroundProjection(random_mount(rng), random_camera(rng))
        uv = np.column_stack((rng.uniform(0, 639, 200), rng.uniform(0, 479, 200)))
        ground, hits = proj.pixels_to_ground(uv)
        assert hits.any()
        # image -> ground -> image
        back = proj.ground_to_pixels(ground[hits])
        worst_px = max(worst_px, float(np.max(np.abs(back - uv[hits]))))
        # ground -> image -> ground (floor points of the view, far ones excluded)
        near = ground[hits][np.hypot(*ground[hits].T) < 5.0]
        again, ok = proj.pixels_to_ground(proj.ground_to_pixels(near))
        assert ok.all()
        scale = 1.0 + np.hypot(*near.T)[:, None]
        worst_m = max(worst_m, float(np.max(np.abs(again - near) / scale)))
    assert worst_px < 1e-6 and worst_m < 1e-7, (worst_px, worst_m)


def test_homography_maps_lines_to_lines() -> None:
    proj = GroundProjection(TILTED, TILTED_CAMERA)
    s = np.linspace(0.0, 0.4, 9)
    ground = np.column_stack((0.2 + s * 0.6, -0.1 + s * 0.8))
    uv = proj.ground_to_pixels(ground)
    centred = uv - uv.mean(axis=0)
    assert np.linalg.svd(centred, compute_uv=False)[1] < 1e-9


def test_downward_mount_is_the_papers_camera() -> None:
    """Extrinsics of the paper's (h, d, phi, beta) give camera.py's image plane exactly."""
    mount = CameraMount(height=1.3, d=0.2, phi=0.4, beta=-0.3)
    proj = GroundProjection(CameraExtrinsics.from_mount(mount), PAPER)
    rng = np.random.default_rng(3)
    in_mount_frame = rng.uniform(-1.0, 1.0, (50, 2))
    c, s = math.cos(mount.beta), math.sin(mount.beta)
    body = in_mount_frame @ np.array([[c, s], [-s, c]]) + (0.2 * math.cos(0.4),
                                                           0.2 * math.sin(0.4))
    expected = PAPER.image_plane_to_pixels(ground_to_image_plane(in_mount_frame, mount))
    assert np.allclose(proj.ground_to_pixels(body), expected, atol=1e-9)
    assert CameraExtrinsics() == CameraExtrinsics.from_mount(CameraMount())
    assert CameraExtrinsics().is_downward and not TILTED.is_downward


def test_horizon_separates_floor_from_sky() -> None:
    proj = GroundProjection(CameraExtrinsics(0.0, 0.0, 0.3, 0.1, math.radians(10.0), 0.0),
                            TILTED_CAMERA)
    a, b, c = proj.horizon()
    rng = np.random.default_rng(5)
    xy_n = rng.uniform(-0.8, 0.8, (500, 2))
    _, hits = proj.normalized_to_ground_points(xy_n)
    below = a * xy_n[:, 0] + b * xy_n[:, 1] + c > 1e-6
    assert np.array_equal(hits, below) and hits.any() and not hits.all()
    assert proj.visible_ground_range()[1] == math.inf  # the horizon is in the image


def test_tilted_turtlebot_mount_sees_0_17_to_0_63_m_ahead() -> None:
    near, far = GroundProjection(TILTED, TILTED_CAMERA).visible_ground_range()
    vfov = 2 * math.atan(239.5 / TILTED_CAMERA.fy)
    assert near == pytest.approx(0.1 + 0.15 / math.tan(math.radians(40) + vfov / 2), abs=2e-3)
    assert far == pytest.approx(0.1 + 0.15 / math.tan(math.radians(40) - vfov / 2), rel=0.05)


@pytest.mark.parametrize("pitch, match", [(-0.2, "looks up"), (0.0, "looks up or level")])
def test_a_mount_looking_up_is_rejected(pitch: float, match: str) -> None:
    proj = GroundProjection(CameraExtrinsics(0.0, 0.0, 0.2, 0.0, pitch, 0.0), TILTED_CAMERA)
    with pytest.raises(ValueError, match=match):
        proj.visible_ground_range()


def test_a_mount_rolled_over_sees_no_floor() -> None:
    # optical axis down but the image rolled about it: still floor; roll the camera upside
    # down with a narrow view pointing past the horizon -> the axis test catches it
    proj = GroundProjection(CameraExtrinsics(0.0, 0.0, 0.2, math.pi, -0.6, 0.0),
                            CameraIntrinsics.from_fov(64, 48, 0.3))
    with pytest.raises(ValueError, match="optical axis must point at the floor"):
        proj.visible_ground_range()


def test_lookahead_outside_the_visible_floor_is_rejected() -> None:
    proj = GroundProjection(TILTED, TILTED_CAMERA)
    assert proj.check_lookahead(0.5) == pytest.approx((0.1725, 0.5), abs=1e-3)
    with pytest.raises(ValueError, match="beyond the visible floor"):
        proj.check_lookahead(0.8)
    with pytest.raises(ValueError, match="nearer than the visible floor"):
        proj.check_lookahead(0.1)
    with pytest.raises(ValueError, match="z must be > 0"):
        CameraExtrinsics(z=0.0)


def virtual_features_through_mount(x: float, y: float, yaw: float, line: GroundLine,
                                   proj: GroundProjection, virtual: VirtualCamera
                                   ) -> tuple[float, float]:
    """Features of the virtual camera from what the mounted camera sees (pixels)."""
    c, s = math.cos(yaw), math.sin(yaw)
    # two world points of the line in view: 0.3 m and 0.45 m ahead along the line's foot
    foot = np.array([line.x0, line.y0]) + line.direction * (
        (np.array([x, y]) - (line.x0, line.y0)) @ line.direction)
    world = np.array([foot + 0.1 * line.direction, foot + 0.25 * line.direction])
    body = (world - (x, y)) @ np.array([[c, -s], [s, c]])
    ground, hits = proj.pixels_to_ground(proj.ground_to_pixels(body))
    assert hits.all()
    return virtual.features_from_ground_points(ground[0], ground[1])


def test_virtual_camera_features_are_the_papers_and_obey_eq_4() -> None:
    """Finite differences of the virtual features along the unicycle equal L_C [v, w]."""
    proj = GroundProjection(TILTED, TILTED_CAMERA)
    rng = np.random.default_rng(7)
    for _ in range(100):
        virtual = VirtualCamera(rng.uniform(0.3, 2.0))
        line = GroundLine(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi))
        yaw = line.heading + rng.uniform(-0.5, 0.5)
        dist = rng.uniform(-0.1, 0.1)
        # a robot 0.3 m behind a point of the line, offset sideways by dist
        p = np.array([line.x0, line.y0]) - 0.3 * np.array([math.cos(yaw), math.sin(yaw)]) \
            + dist * line.left_normal
        v, w, h = rng.uniform(-1, 1), rng.uniform(-1, 1), 1e-6
        rho, theta = virtual_features_through_mount(p[0], p[1], yaw, line, proj, virtual)
        truth = line_features(p[0], p[1], yaw, line, virtual.mount)
        assert rho == pytest.approx(truth[0], abs=1e-9)
        assert wrap_angle(theta - truth[1]) == pytest.approx(0.0, abs=1e-9)
        states = [virtual_features_through_mount(
            p[0] + k * h * v * math.cos(yaw), p[1] + k * h * v * math.sin(yaw), yaw + k * h * w,
            line, proj, virtual) for k in (-1, 1)]
        rho_dot = (states[1][0] - states[0][0]) / (2 * h)
        theta_dot = wrap_angle(states[1][1] - states[0][1]) / (2 * h)
        expected = feature_rates(theta, v, w, virtual.gamma)
        assert rho_dot == pytest.approx(expected[0], abs=1e-5)
        assert theta_dot == pytest.approx(expected[1], abs=1e-5)


def test_line_in_body_inverts_the_features() -> None:
    virtual = VirtualCamera(0.5)
    line = virtual.line_in_body(0.3, 0.7)
    assert line_features(0.0, 0.0, 0.0, line, virtual.mount) == pytest.approx((0.3, 0.7))
