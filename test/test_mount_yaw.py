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
Misalignment of the believed mount (docs/camera_mount.md, sections 5-6), without DDS.

What a wrong yaw / height / lateral offset does to the measured virtual features (checked
through the tilted camera's pixels), the yaw estimate's Lyapunov function, and its
equilibrium in a kinematic closed loop.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from visionpf_ros.core.control.approach import ApproachAngle
from visionpf_ros.core.geometry.camera import CameraIntrinsics, GroundLine, line_features
from visionpf_ros.core.control.controller import (CONTROLLER_PARAMETERS, ControllerConfig, Mode,
                                                  PathFollowingController)
from visionpf_ros.core.control.laws import Gains, Reference
from visionpf_ros.core.geometry.mount import (CameraExtrinsics, GroundProjection, VirtualCamera,
                                              rotate_line_about)

TURTLE = CameraIntrinsics.from_fov(640, 480, math.radians(62.0))
TRUE = CameraExtrinsics(0.1, 0.0, 0.15, 0.0, math.radians(40.0), 0.0)
VIRTUAL = VirtualCamera(1.0)


def measured(line: GroundLine, believed: CameraExtrinsics, true: CameraExtrinsics = TRUE
             ) -> tuple[float, float]:
    """Virtual features of a base_link line as seen through ``true``, mapped with ``believed``."""
    pts = np.array([line.x0, line.y0]) + np.outer([0.25, 0.4], line.direction) - np.outer(
        [line.direction @ (line.x0, line.y0)] * 2, line.direction)  # two points ahead
    uv = GroundProjection(true, TURTLE).ground_to_pixels(pts)
    ground, hits = GroundProjection(believed, TURTLE).pixels_to_ground(uv)
    assert hits.all()
    return VIRTUAL.features_from_ground_points(ground[0], ground[1])


def body_line(rho: float, theta: float) -> GroundLine:
    return VIRTUAL.line_in_body(rho, theta)


@pytest.mark.parametrize("rho, theta", [(0.0, 0.0), (0.05, 0.2), (-0.08, -0.3)])
@pytest.mark.parametrize("error_deg", [2.0, -5.0, 10.0])
def test_a_yaw_error_turns_the_floor_about_the_optical_centre(rho, theta, error_deg) -> None:
    """beta_true - beta_believed = b: measured = true turned by -b about the optical centre."""
    b = math.radians(error_deg)
    believed = CameraExtrinsics(TRUE.x, TRUE.y, TRUE.z, TRUE.roll, TRUE.pitch, TRUE.yaw - b)
    got = measured(body_line(rho, theta), believed)
    assert got == pytest.approx(rotate_line_about(rho, theta, -b, TRUE.x, TRUE.y),
                                abs=1e-9)
    # at the equilibrium (theta = 0) the measured heading is -b and rho is off by gamma x sin b
    if theta == 0.0 and rho == 0.0:
        assert got[1] == pytest.approx(-b) and got[0] == pytest.approx(TRUE.x * math.sin(b))


@pytest.mark.parametrize("ratio", [0.8, 1.2])
def test_a_height_error_is_a_gamma_error(ratio: float) -> None:
    """
    Believed height k h: the floor seen scales by k about the optical centre's foot.

    s_measured = k s + (1 - k) n . c: with the centre's foot at base_link's origin exactly
    a gamma error (gamma k), and with the camera ahead of the axle the extra term
    -(1 - k) c_x sin(theta) vanishes at the equilibrium theta = 0.
    """
    believed = CameraExtrinsics(TRUE.x, TRUE.y, ratio * TRUE.z, TRUE.roll, TRUE.pitch, TRUE.yaw)
    for rho, theta in [(0.05, 0.0), (-0.03, 0.0), (0.04, 0.3)]:
        got = measured(body_line(rho, theta), believed)
        assert got[1] == pytest.approx(theta, abs=1e-9)
        assert got[0] == pytest.approx(ratio * rho - (1 - ratio) * TRUE.x * math.sin(theta),
                                       abs=1e-9)
    centred = CameraExtrinsics(0.0, 0.0, TRUE.z, 0.0, TRUE.pitch, 0.0)
    believed = CameraExtrinsics(0.0, 0.0, ratio * TRUE.z, 0.0, TRUE.pitch, 0.0)
    got = measured(body_line(0.04, 0.3), believed, centred)
    assert got == pytest.approx((ratio * 0.04, 0.3), abs=1e-9)


def test_a_lateral_offset_error_shifts_the_line() -> None:
    believed = CameraExtrinsics(TRUE.x, TRUE.y + 0.02, TRUE.z, TRUE.roll, TRUE.pitch, TRUE.yaw)
    for rho, theta in [(0.0, 0.0), (0.04, 0.3)]:
        got = measured(body_line(rho, theta), believed)
        assert got == pytest.approx((rho + 0.02 * math.cos(theta), theta), abs=1e-9)


def test_a_pitch_error_keeps_the_line_straight_ahead() -> None:
    """The camera's vertical plane maps to itself: the equilibrium line is seen exactly."""
    believed = CameraExtrinsics(TRUE.x, TRUE.y, TRUE.z, TRUE.roll, TRUE.pitch + 0.05, TRUE.yaw)
    assert measured(body_line(0.0, 0.0), believed) == pytest.approx((0.0, 0.0), abs=1e-9)
    off = measured(body_line(0.03, 0.2), believed)
    assert abs(off[1] - 0.2) > 1e-3  # elsewhere the map is distorted


def test_rotation_about_a_point_is_a_rigid_motion() -> None:
    rho, theta = rotate_line_about(0.1, 0.3, 0.2, 0.2, -0.1)
    assert rotate_line_about(rho, theta, -0.2, 0.2, -0.1) == pytest.approx((0.1, 0.3))
    # the pivot on the line: the line keeps passing through it
    pivot = body_line(0.1, 0.3)
    r, t = rotate_line_about(0.1, 0.3, 0.4, pivot.x0, pivot.y0)
    assert line_features(0.0, 0.0, 0.0, GroundLine(pivot.x0, pivot.y0, t)) == pytest.approx(
        (r, t))


def kinematic_loop(yaw_error: float, estimate: bool, seconds: float = 60.0, dt: float = 0.01,
                   pivot: tuple[float, float] = (0.1, 0.0), lambda_beta: float = 0.5,
                   gamma: float = 1.0):
    """
    Unicycle following w_cmd exactly; the measurement is turned by -yaw_error about pivot.

    Returns times, cross-track [m], beta_hat and the Lyapunov function of section 5.
    """
    gains = Gains(approach=ApproachAngle(math.pi / 4, 3.0))
    cfg = ControllerConfig(mode=Mode.KINEMATIC, gains=gains, gamma=gamma, yaw_estimate=estimate,
                           lambda_beta=lambda_beta, yaw_pivot_x=pivot[0], yaw_pivot_y=pivot[1])
    ctl = PathFollowingController(cfg)
    line = GroundLine(0.0, 0.0, 0.0)
    x, y, yaw, v = 0.0, -0.1, 0.2, 0.3
    out = []
    for k in range(int(seconds / dt)):
        rho, theta = line_features(x, y, yaw, line)
        rho_m, theta_m = rotate_line_about(rho, theta, -yaw_error, *pivot)
        rho_c, theta_c = ctl.centred_features(rho_m, theta_m)
        res = ctl.step(rho_c, theta_c, v, 0.0, Reference(v), dt)
        e = res.state["e"]
        # V of section 6 with the plant's gamma = 1
        out.append((k * dt, -y, ctl.beta_hat,
                    0.5 * e * e + (ctl.beta_hat - yaw_error) ** 2 / (2 * lambda_beta)))
        w = res.w_cmd
        x += v * dt * math.cos(yaw)
        y += v * dt * math.sin(yaw)
        yaw += w * dt
    return np.array(out).T


def test_without_the_estimate_a_yaw_error_leaves_the_predicted_offset() -> None:
    b = math.radians(5.0)
    t, d, beta, _ = kinematic_loop(b, estimate=False)
    # section 5: theta_m = -b and K (theta_m - delta(rho_m)) = delta'(rho_m) gamma v sin theta_m
    theta_a, k, v = math.pi / 4, 3.0, 0.3
    lo, hi = -1.0, 1.0
    for _ in range(200):  # bisection of the fixed point in x = tanh(k rho_m)
        x = 0.5 * (lo + hi)
        f = (-b + theta_a * x) - theta_a * k * (1 - x * x) * v * math.sin(b)
        lo, hi = (lo, x) if f > 0 else (x, hi)
    rho_m = math.atanh(x) / k
    predicted = rho_m - TRUE.x * math.sin(b)  # the measured line is gamma c_x sin b off
    assert np.all(beta == 0.0)
    assert abs(d[-1]) > 0.02 and d[-1] == pytest.approx(predicted, rel=0.01)


@pytest.mark.slow
def test_the_yaw_estimate_removes_the_offset_and_v_never_increases() -> None:
    b = math.radians(5.0)
    t, d, beta, lyap = kinematic_loop(b, estimate=True, pivot=(0.0, 0.0))
    assert beta[-1] == pytest.approx(b, abs=1e-4) and abs(d[-1]) < 1e-4
    # exact for a pivot at base_link's origin up to O(beta error^2): V non-increasing once
    # the robot is near the line (the start's transient is nonlinear in theta)
    settled = t >= 5.0
    assert np.all(np.diff(lyap[settled]) <= 1e-9)
    # with the real pivot (the optical centre ahead of the axle) the same equilibrium, also
    # when the law's gamma is 50 % off (the pivot is in image-plane units, no gamma needed)
    for gamma in (1.0, 0.5):
        _, d, beta, _ = kinematic_loop(b, estimate=True, gamma=gamma, seconds=150.0)
        assert beta[-1] == pytest.approx(b, abs=1e-4) and abs(d[-1]) < 1e-4, gamma


def test_the_yaw_estimate_is_off_by_default_and_projected() -> None:
    cfg = CONTROLLER_PARAMETERS.build()
    assert not cfg.yaw_estimate
    t, d, beta, _ = kinematic_loop(math.radians(30.0), estimate=True, seconds=30.0)
    assert np.max(np.abs(beta)) <= 0.35
    with pytest.raises(ValueError, match="yaw_bound must be > 0"):
        ControllerConfig(yaw_bound=0.0)
