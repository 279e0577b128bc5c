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
Property tests of the robot model, the approach angle and the feature predictor.

Torque mappings, saturation, the approach angle's derivatives, and the feature predictor
(exact for a constant twist, latency compensation by replay).
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visionpf_ros.core.control.approach import ApproachAngle
from visionpf_ros.core.geometry.camera import CameraMount, GroundLine, line_features, wrap_angle
from visionpf_ros.core.control.interaction import feature_rates
from visionpf_ros.core.control.plant import ReferencePlant
from visionpf_ros.core.control.predictor import FeaturePredictor, propagate
from visionpf_ros.core.control.robot import (RobotParams, accelerations_from_commands,
                                             commands_from_accelerations,
                                             commands_from_force_moment, commands_from_torques,
                                             force_moment_from_torques, saturate_torques,
                                             torques_from_commands, torques_from_force_moment,
                                             unicycle_step)

torque = st.floats(-100, 100, allow_nan=False)
positive = st.floats(0.05, 50, allow_nan=False)


@given(torque, torque)
def test_commands_and_torques_are_inverse(tau_l, tau_r):
    back = torques_from_commands(*commands_from_torques(tau_l, tau_r))
    assert back == pytest.approx((tau_l, tau_r), abs=1e-9)


@given(torque, torque, positive, positive, positive, positive)
def test_force_moment_mapping_is_inverse_and_matches_the_dynamics(tau_l, tau_r, m, inertia,
                                                                  half_track, r):
    robot = RobotParams(m, inertia, half_track, r)
    force, moment = force_moment_from_torques(tau_l, tau_r, robot)
    assert torques_from_force_moment(force, moment, robot) == pytest.approx((tau_l, tau_r),
                                                                            abs=1e-6)
    # eq. 5 and eq. 6 (with p2 = m r in the first line) describe the same accelerations
    u_com, u_dif = commands_from_torques(tau_l, tau_r)
    assert force / m == pytest.approx(u_com / robot.p2, rel=1e-9, abs=1e-12)
    assert moment / inertia == pytest.approx(u_dif / robot.p1, rel=1e-9, abs=1e-12)
    assert accelerations_from_commands(u_com, u_dif, robot) == pytest.approx(
        (force / m, moment / inertia), rel=1e-9, abs=1e-12)
    assert commands_from_accelerations(*accelerations_from_commands(u_com, u_dif, robot),
                                       robot) == pytest.approx((u_com, u_dif), rel=1e-9, abs=1e-9)
    assert commands_from_force_moment(force, moment, robot) == pytest.approx((u_com, u_dif),
                                                                             rel=1e-9, abs=1e-9)


def test_right_wheel_torque_turns_counter_clockwise():
    _, moment = force_moment_from_torques(0.0, 1.0, RobotParams())
    assert moment > 0
    state = ReferencePlant(RobotParams()).step(np.zeros(5), 0.0, 1.0, 0.1)
    assert state[4] > 0


@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), positive)
def test_saturation_keeps_limits_and_steering_first(u_com, u_dif, limit):
    tau_l, tau_r, saturated = saturate_torques(u_com, u_dif, limit)
    assert abs(tau_l) <= limit * (1 + 1e-12) and abs(tau_r) <= limit * (1 + 1e-12)
    com, dif = commands_from_torques(tau_l, tau_r)
    need = abs(u_com) / 2 + abs(u_dif) / 2   # the larger wheel's torque, unsaturated
    if need <= limit * (1 - 1e-12):
        assert not saturated and (com, dif) == pytest.approx((u_com, u_dif), abs=1e-9)
    elif need > limit * (1 + 1e-12):
        assert saturated
    # within a rounding of the limit either answer is right (0.05 + 0.05000000000000001)
    if abs(u_dif) <= 2 * limit:
        assert dif == pytest.approx(u_dif, abs=1e-9)  # the steering part is kept whole
        assert com * u_com >= 0  # forward part only reduced, never reversed


@given(st.floats(-5, 5), st.floats(0.05, math.pi / 2), st.floats(0.1, 5), st.sampled_from([1, -1]))
def test_approach_angle_derivatives_match_finite_differences(rho, theta_a, k, sign):
    approach = ApproachAngle(theta_a, k)
    h = 1e-5
    delta, d1, d2 = approach.evaluate(rho, sign)
    up, down = approach.evaluate(rho + h, sign), approach.evaluate(rho - h, sign)
    assert d1 == pytest.approx((up[0] - down[0]) / (2 * h), rel=1e-5, abs=1e-7)
    assert d2 == pytest.approx((up[1] - down[1]) / (2 * h), rel=1e-5, abs=1e-6)
    assert abs(delta) <= theta_a
    assert delta * rho * sign <= 0  # steers towards the line


@settings(max_examples=200)
@given(st.floats(-1.4, 1.4), st.floats(-math.pi, math.pi), st.floats(-2, 2), st.floats(-3, 3),
       st.floats(-1.0, 1.0), st.floats(0.3, 3))
def test_predictor_is_exact_for_a_constant_twist(x0, yaw, v, w, dt, height):
    line = GroundLine.from_slope_intercept(1.0, 0.0)
    mount = CameraMount(height=height)
    rho0, theta0 = line_features(x0, -1.0, yaw, line, mount)
    pred = FeaturePredictor(mount.gamma)
    pred.add_odometry(0.0, v, w)
    pred.add_frame(0.0, rho0, theta0)
    rho, theta = pred.predict(dt)
    expected = line_features(*unicycle_step(x0, -1.0, yaw, v, w, dt), line, mount)
    assert rho == pytest.approx(expected[0], abs=1e-9)
    assert wrap_angle(theta - expected[1]) == pytest.approx(0.0, abs=1e-9)


def simulate_twists(seconds, dt=0.02, seed=0):
    """Draw a varying piecewise-constant twist and the exact poses at each sample."""
    rng = np.random.default_rng(seed)
    pose = (0.0, -1.0, 0.3)
    samples = []
    for k in range(int(round(seconds / dt))):
        v, w = 0.5 + 0.3 * math.sin(0.7 * k * dt), rng.uniform(-1, 1)
        samples.append((k * dt, v, w, pose))
        pose = unicycle_step(*pose, v, w, dt)
    return samples, pose


def test_predictor_replays_odometry_after_a_late_frame():
    """
    A frame delivered late still gives the exact features.

    Captured at t = 0.1 s but delivered at t = 0.3 s (after the odometry up to 0.3 s), it
    gives the exact features at 0.35 s for the motion the odometry describes (the last
    twist held after 0.3 s).
    """
    line, mount = GroundLine.from_slope_intercept(1.0, 0.0), CameraMount(height=1.0)
    samples, _ = simulate_twists(0.4)
    pred = FeaturePredictor(mount.gamma)
    for t, v, w, _ in samples:
        if t <= 0.3 + 1e-9:
            pred.add_odometry(t, v, w)
    frame_pose = next(p for t, _, _, p in samples if abs(t - 0.1) < 1e-9)
    assert pred.add_frame(0.1, *line_features(*frame_pose, line, mount))
    t_query = 0.35
    last = next(s for s in samples if abs(s[0] - 0.3) < 1e-9)
    pose = unicycle_step(*last[3], last[1], last[2], t_query - last[0])
    truth = line_features(*pose, line, mount)
    assert pred.predict(t_query) == pytest.approx(truth, abs=1e-9)
    # an older frame than the anchor is ignored
    assert not pred.add_frame(0.05, 9.0, 9.0)
    assert pred.predict(t_query) == pytest.approx(truth, abs=1e-9)


def test_predictor_accepts_out_of_order_odometry_and_prunes_history():
    pred = FeaturePredictor(1.0, history=0.5)
    for t in (0.04, 0.0, 0.02):
        pred.add_odometry(t, 1.0, 0.0)
    pred.add_frame(0.0, 0.5, 0.2)
    assert pred.predict(0.06)[0] == pytest.approx(0.5 + 0.06 * math.sin(0.2))
    for k in range(3, 200):
        pred.add_odometry(k * 0.02, 1.0, 0.0)
    assert pred.predict(1.0) is not None  # anchor kept its odometry
    pred.add_frame(3.9, 0.0, 0.0)
    pred.add_odometry(4.0, 1.0, 0.0)
    oldest, newest = pred.odometry_span
    assert newest == 4.0 and oldest >= 3.9 - 0.5 - 0.02 - 1e-9


def test_propagate_matches_the_closed_form_and_is_continuous_at_the_series_switch():
    rho, theta, v, dt, gamma = 0.3, 0.7, 1.2, 0.5, 1.3
    w = 0.3
    closed = rho + gamma * v * (math.cos(theta - w * dt) - math.cos(theta)) / w
    assert propagate(rho, theta, v, w, dt, gamma) == pytest.approx((closed, theta - w * dt),
                                                                   abs=1e-14)
    w_switch = 2e-4 / dt  # |w dt / 2| = 1e-4: series below, sin(x)/x above
    for w in (w_switch * (1 - 1e-6), w_switch * (1 + 1e-6)):
        closed = rho + gamma * v * (math.cos(theta - w * dt) - math.cos(theta)) / w
        assert propagate(rho, theta, v, w, dt, gamma)[0] == pytest.approx(closed, abs=1e-11)
    assert propagate(rho, theta, v, 0.0, dt, gamma)[0] == pytest.approx(
        rho + gamma * v * dt * math.sin(theta), abs=1e-15)


@given(st.floats(-1.4, 1.4), st.floats(-math.pi, math.pi), st.floats(-2, 2), st.floats(-3, 3),
       st.floats(0.3, 3))
def test_propagate_integrates_the_feature_rates(rho, theta, v, w, gamma):
    """d/dt of the exact propagation at dt = 0 is eq. 3-4 (central difference)."""
    h = 1e-6
    plus, minus = propagate(rho, theta, v, w, h, gamma), propagate(rho, theta, v, w, -h, gamma)
    rates = ((plus[0] - minus[0]) / (2 * h), (plus[1] - minus[1]) / (2 * h))
    assert rates == pytest.approx(feature_rates(theta, v, w, gamma), abs=1e-6)
