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

"""Wheel odometry (sim_node.odometry) and the wheel kinematics it uses, without DDS."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim_node.odometry import WheelOdometry
from sim_node.physics import DiffDrivePhysics, PhysicsParams
from visionpf_ros.core.control.robot import (RobotParams, twist_from_wheel_speeds,
                                             wheel_speeds_from_twist)

ROBOT = RobotParams()  # l = 0.5 m, r = 0.25 m
NS = 1_000_000_000
T_S = 20_000_000  # 50 Hz


@given(st.floats(-5, 5), st.floats(-5, 5))
def test_wheel_kinematics_invert_each_other(v: float, w: float) -> None:
    omega_l, omega_r = wheel_speeds_from_twist(v, w, ROBOT)
    # Each wheel's contact point moves at v -/+ l w along the body x axis.
    assert omega_l * ROBOT.wheel_radius == pytest.approx(v - ROBOT.half_track * w, abs=1e-12)
    assert omega_r * ROBOT.wheel_radius == pytest.approx(v + ROBOT.half_track * w, abs=1e-12)
    assert twist_from_wheel_speeds(omega_l, omega_r, ROBOT) == pytest.approx((v, w), abs=1e-12)


def test_without_noise_the_twist_is_the_true_one_and_the_pose_starts_at_the_origin() -> None:
    physics = DiffDrivePhysics(PhysicsParams(), 3.0, -2.0, 1.0, v=0.8, w=0.3)
    odometry = WheelOdometry(ROBOT)
    first = odometry.update(0, *physics.wheel_speeds)
    assert (first.x, first.y, first.yaw) == (0.0, 0.0, 0.0)  # frame odom = the start pose
    assert (first.v, first.w) == pytest.approx((0.8, 0.3), abs=1e-12)
    assert odometry.twist_variance == (0.0, 0.0)


def test_dead_reckoning_of_a_constant_twist_follows_the_circle() -> None:
    v, w = 0.5, 0.4
    odometry = WheelOdometry(ROBOT)
    speeds = wheel_speeds_from_twist(v, w, ROBOT)
    for k in range(501):  # 10 s at 50 Hz
        sample = odometry.update(k * T_S, *speeds)
    t = 10.0
    # Exact arc from the origin, heading 0: radius v / w about (0, v / w); only rounding.
    assert sample.yaw == pytest.approx(w * t, abs=1e-12)
    assert sample.x == pytest.approx(v / w * math.sin(w * t), abs=1e-12)
    assert sample.y == pytest.approx(v / w * (1.0 - math.cos(w * t)), abs=1e-12)


def test_dead_reckoning_integrates_over_the_interval_since_the_previous_reading() -> None:
    odometry = WheelOdometry(ROBOT)
    odometry.update(0, 0.0, 0.0)
    speeds = wheel_speeds_from_twist(1.0, 0.0, ROBOT)
    assert odometry.update(T_S, *speeds).x == pytest.approx(0.02)
    assert odometry.update(5 * T_S, *speeds).x == pytest.approx(0.1)


def test_noise_is_seeded_per_wheel_and_its_variance_is_the_reported_one() -> None:
    sigma = 0.4
    speeds = wheel_speeds_from_twist(0.5, 0.2, ROBOT)

    def twists(seed: int) -> np.ndarray:
        odometry = WheelOdometry(ROBOT, sigma, seed)
        return np.array([(s.v, s.w) for s in (odometry.update(k * T_S, *speeds)
                                              for k in range(20000))])

    a = twists(7)
    np.testing.assert_array_equal(a, twists(7))
    assert not np.array_equal(a, twists(8))
    var_v, var_w = WheelOdometry(ROBOT, sigma).twist_variance
    r, half_track = ROBOT.wheel_radius, ROBOT.half_track
    assert var_v == pytest.approx((r * sigma) ** 2 / 2.0, rel=1e-12)
    assert var_w == pytest.approx((r * sigma) ** 2 / (2.0 * half_track ** 2), rel=1e-12)
    assert np.var(a[:, 0]) == pytest.approx(var_v, rel=0.05)
    assert np.var(a[:, 1]) == pytest.approx(var_w, rel=0.05)
    # The wheels' noises are independent, so v and w (sum and difference) are uncorrelated.
    assert abs(np.corrcoef(a.T)[0, 1]) < 0.03
    assert a.mean(axis=0) == pytest.approx((0.5, 0.2), abs=0.01)


def test_the_noise_may_change_during_a_run_but_not_below_zero() -> None:
    odometry = WheelOdometry(ROBOT)
    odometry.wheel_speed_noise = 0.1
    assert odometry.twist_variance[0] > 0.0
    with pytest.raises(ValueError, match="wheel_speed_noise"):
        odometry.wheel_speed_noise = -0.1
    with pytest.raises(ValueError, match="wheel_speed_noise"):
        WheelOdometry(ROBOT, -1.0)
