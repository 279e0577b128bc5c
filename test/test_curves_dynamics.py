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
Curved-path feature dynamics, prediction and laws against the camera model.

The true features of an arc come from ``core.geometry.path`` (nearest point in the world frame,
then scaled into the image plane); the Frenet-form rates (``interaction.feature_rates`` with
kappa), the osculating-circle propagation and the curved laws are checked against them.
"""
import math

import numpy as np
import pytest

from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, wrap_angle
from visionpf_ros.core.control.interaction import (curvature_ratio, feature_rates, frenet_factor,
                                                   to_virtual_centred)
from visionpf_ros.core.control.laws import (Estimates, Gains, Measurement, Reference,
                                            adaptive_dynamic_law, adaptive_kinematic_law,
                                            dynamic_law, kinematic_law)
from visionpf_ros.core.geometry.path import Path
from visionpf_ros.core.control.predictor import FeaturePredictor, propagate
from visionpf_ros.core.control.robot import RobotParams, commands_from_force_moment, unicycle_step

RNG = np.random.default_rng(2003)


def random_arc_state(rng, max_offset=0.6):
    """Draw a circle of radius 0.5-5 m, either direction, and a pose near it (|d| < 0.6 R)."""
    radius = rng.uniform(0.5, 5.0)
    centre = rng.uniform(-3, 3, 2)
    swept = 2 * math.pi * rng.choice([-1.0, 1.0])
    path = Path.arc(*centre, radius, rng.uniform(-math.pi, math.pi), swept)
    angle = rng.uniform(-math.pi, math.pi)
    r = radius * (1.0 + rng.uniform(-max_offset, max_offset))
    x, y = centre + r * np.array([math.cos(angle), math.sin(angle)])
    tangent = angle + math.copysign(math.pi / 2, swept)
    yaw = tangent + rng.uniform(-1.2, 1.2)
    return path, (float(x), float(y), float(yaw))


def true_features(path, pose, mount):
    rho, theta, kappa, _ = path.features(*pose, mount)
    return rho, theta, kappa


def test_path_features_match_the_projected_image_of_the_arc():
    """
    Nearest image point, its tangent and the image curvature of projected tape points.

    The arc's points are projected through the camera model (ground -> mounting frame ->
    pixels -> image plane), independently of ``Path.features``.
    """
    intr = CameraIntrinsics.from_fov(640, 480, 2.2)
    for _ in range(20):
        path, pose = random_arc_state(RNG)
        mount = CameraMount(height=RNG.uniform(0.5, 2.0))
        rho, theta, kappa = true_features(path, pose, mount)
        s = np.linspace(0, path.length, 40001)
        gx, gy = path.points(s)
        x, y, yaw = pose
        c, sn = math.cos(yaw), math.sin(yaw)
        mx, my = c * (gx - x) + sn * (gy - y), -sn * (gx - x) + c * (gy - y)
        im = intr.pixels_to_image_plane(intr.image_plane_to_pixels(
            mount.gamma * np.column_stack((mx, my))))
        k = int(np.argmin(np.hypot(im[:, 0], im[:, 1])))
        d = np.gradient(im, axis=0)
        dd = np.gradient(d, axis=0)
        theta_im = math.atan2(d[k, 1], d[k, 0])
        rho_im = -math.sin(theta_im) * im[k, 0] + math.cos(theta_im) * im[k, 1]
        kappa_im = (d[k, 0] * dd[k, 1] - d[k, 1] * dd[k, 0]) / np.hypot(*d[k]) ** 3
        assert rho == pytest.approx(rho_im, abs=1e-6)
        assert wrap_angle(theta - theta_im) == pytest.approx(0.0, abs=1e-4)
        assert kappa == pytest.approx(kappa_im, rel=1e-3)
        radius = path.length / (2 * math.pi)
        sign = 1.0 if path.segments[0].kappa > 0 else -1.0
        assert kappa == pytest.approx(sign / radius / mount.gamma, rel=1e-12)  # kappa / gamma


@pytest.mark.parametrize("height", [0.5, 1.0, 2.0])
def test_curved_feature_rates_match_finite_differences_on_random_arcs(height):
    """theta_dot = -w + gamma v kappa cos(theta) / (1 + kappa rho), rho_dot = gamma v sin."""
    mount = CameraMount(height=height)
    h = 1e-6
    for _ in range(300):
        path, pose = random_arc_state(RNG)
        v, w = RNG.uniform(-2, 2), RNG.uniform(-2, 2)
        rho, theta, kappa = true_features(path, pose, mount)
        plus = true_features(path, unicycle_step(*pose, v, w, h), mount)
        minus = true_features(path, unicycle_step(*pose, v, w, -h), mount)
        fd = ((plus[0] - minus[0]) / (2 * h), wrap_angle(plus[1] - minus[1]) / (2 * h))
        got = feature_rates(theta, v, w, mount.gamma, rho=rho, kappa=kappa)
        np.testing.assert_allclose(got, fd, rtol=1e-5, atol=1e-5)
        # the straight-line model misses the path's turn by exactly the curvature term
        straight = feature_rates(theta, v, w, mount.gamma)
        assert got[1] - straight[1] == pytest.approx(
            mount.gamma * v * curvature_ratio(rho, theta, kappa), abs=1e-12)


def test_frenet_singularity_is_named():
    """At the centre of curvature 1 + kappa rho = 0 and the nearest point is undefined."""
    path = Path.arc(0.0, 0.0, 1.0)
    rho, theta, kappa, _ = path.features(1e-4, 0.0, 0.5)
    assert 1.0 + kappa * rho == pytest.approx(1e-4, abs=1e-9)
    with pytest.raises(ValueError, match="centre of curvature"):
        frenet_factor(rho, kappa)
    with pytest.raises(ValueError, match="centre of curvature"):
        feature_rates(theta, 1.0, 0.0, 1.0, rho=rho, kappa=kappa)


def test_propagation_on_an_arc_is_exact_for_a_constant_twist():
    for _ in range(300):
        path, pose = random_arc_state(RNG, max_offset=0.4)
        gamma = RNG.uniform(0.5, 2.0)
        mount = CameraMount(height=1.0 / gamma)
        v, w, dt = RNG.uniform(-2, 2), RNG.uniform(-2, 2), RNG.uniform(-0.15, 0.15)
        rho, theta, kappa = true_features(path, pose, mount)
        after = true_features(path, unicycle_step(*pose, v, w, dt), mount)
        got = propagate(rho, theta, v, w, dt, gamma, kappa)
        assert got[0] == pytest.approx(after[0], abs=1e-9)
        assert wrap_angle(got[1] - after[1]) == pytest.approx(0.0, abs=1e-9)


def test_predictor_replays_odometry_along_the_arc():
    path, pose = Path.arc(0.0, 0.0, 1.0), (1.1, 0.0, math.pi / 2 + 0.2)
    mount = CameraMount()
    predictor = FeaturePredictor(1.0)
    rho, theta, kappa = true_features(path, pose, mount)
    predictor.add_frame(0.0, rho, theta, kappa)
    x = pose
    for k in range(10):
        v, w = 0.5 + 0.05 * k, 0.3 - 0.07 * k
        predictor.add_odometry(0.02 * k, v, w)
        x = unicycle_step(*x, v, w, 0.02)
    got = predictor.predict_curved(0.2)
    want = true_features(path, x, mount)
    assert got[0] == pytest.approx(want[0], abs=1e-9)
    assert wrap_angle(got[1] - want[1]) == pytest.approx(0.0, abs=1e-9)
    assert got[2] == kappa
    assert predictor.predict(0.2) == got[:2]


def test_offset_camera_features_map_to_the_centred_camera_on_arcs():
    for _ in range(300):
        path, pose = random_arc_state(RNG, max_offset=0.3)
        gamma = RNG.uniform(0.5, 2.0)
        mount = CameraMount(height=1.0 / gamma, d=RNG.uniform(0.0, 0.3),
                            phi=RNG.uniform(-math.pi, math.pi),
                            beta=RNG.uniform(-math.pi, math.pi))
        rho_c, theta_c, kappa = true_features(path, pose, mount)
        rho0, theta0, kappa0 = true_features(path, pose, CameraMount(height=1.0 / gamma))
        if frenet_factor(rho0, kappa0) < 0.2:
            continue
        got = to_virtual_centred(rho_c, theta_c, gamma, mount, kappa)
        assert kappa == kappa0
        assert got[0] == pytest.approx(rho0, abs=1e-9)
        assert wrap_angle(got[1] - theta0) == pytest.approx(0.0, abs=1e-9)


def random_curved_measurement(rng):
    while True:
        meas = Measurement(*rng.uniform([-1.5, -1.5, -2, -2, -2], [1.5, 1.5, 2, 2, 2]))
        if frenet_factor_ok(meas):
            return meas


def frenet_factor_ok(meas):
    return 1.0 + meas.kappa * meas.rho > 0.2


def test_curved_laws_tend_to_the_straight_ones_as_kappa_goes_to_zero():
    """The general (kappa != 0) expressions reduce to the paper's at kappa = 0."""
    gains = Gains()
    for _ in range(200):
        m = Measurement(*RNG.uniform([-1.5, -1.5, -2, -2], [1.5, 1.5, 2, 2]))
        tiny = Measurement(m.rho, m.theta, m.v, m.w, 1e-13)
        ref = Reference(RNG.uniform(-2, 2), RNG.uniform(-1, 1))
        est = Estimates(*RNG.uniform(0.2, 3.0, 5))
        for straight, curved in [
                (kinematic_law(m, ref, est.gamma, gains), kinematic_law(tiny, ref, est.gamma,
                                                                        gains)),
                (adaptive_kinematic_law(m, ref, est.gamma, gains),
                 adaptive_kinematic_law(tiny, ref, est.gamma, gains))]:
            assert curved.w == pytest.approx(straight.w, rel=1e-9, abs=1e-9)
            assert curved.gamma_dot == pytest.approx(straight.gamma_dot, rel=1e-9, abs=1e-9)
        a = adaptive_dynamic_law(m, ref, est, gains)
        b = adaptive_dynamic_law(tiny, ref, est, gains)
        assert b.u_dif == pytest.approx(a.u_dif, rel=1e-9, abs=1e-9)
        assert b.rates == pytest.approx(a.rates, rel=1e-9, abs=1e-9)
        robot = RobotParams()
        d1 = dynamic_law(m, ref, robot, est.gamma, gains)
        d2 = dynamic_law(tiny, ref, robot, est.gamma, gains)
        assert d2.moment == pytest.approx(d1.moment, rel=1e-9, abs=1e-9)


def test_zero_curvature_is_the_straight_line_code_path_bit_for_bit():
    gains = Gains()
    for _ in range(100):
        values = RNG.uniform([-1.5, -1.5, -2, -2], [1.5, 1.5, 2, 2])
        m0, m1 = Measurement(*values), Measurement(*values, 0.0)
        ref = Reference(RNG.uniform(-2, 2))
        est = Estimates(*RNG.uniform(0.2, 3.0, 5))
        assert (adaptive_dynamic_law(m0, ref, est, gains)
                == adaptive_dynamic_law(m1, ref, est, gains))
        assert propagate(*values, 0.01, 1.0) == propagate(*values, 0.01, 1.0, 0.0)


def test_theorem_2_is_eq_14_with_frozen_exact_estimates_on_curves():
    gains = Gains()
    frozen = Gains(lambda_gamma=1e-12)
    for _ in range(200):
        meas = random_curved_measurement(RNG)
        ref = Reference(RNG.uniform(-2, 2), RNG.uniform(-1, 1))
        gamma = RNG.uniform(0.5, 2)
        robot = RobotParams(*RNG.uniform([1, 0.1, 0.1, 0.05], [20, 3, 1, 0.5]))
        dyn = dynamic_law(meas, ref, robot, gamma, gains)
        ada = adaptive_dynamic_law(meas, ref, Estimates.from_model(robot, gamma), frozen)
        u_com, u_dif = commands_from_force_moment(dyn.force, dyn.moment, robot)
        assert ada.u_dif == pytest.approx(u_dif, rel=1e-9, abs=1e-9)
        assert ada.u_com == pytest.approx(u_com, rel=1e-12, abs=1e-12)
        assert ada.w_r == pytest.approx(dyn.w_r)
