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
The feature dynamics (eq. 3-4, and the offset-camera form) against finite differences.

Of the camera model's projection, over many random robot states and camera mounts.
"""
import math

import numpy as np
import pytest

from visionpf_ros.core.geometry.camera import CameraMount, GroundLine, line_features, wrap_angle
from visionpf_ros.core.control.interaction import (feature_rates, rho_acceleration,
                                                   to_virtual_centred)
from visionpf_ros.core.control.robot import unicycle_step

RNG = np.random.default_rng(20031)


def random_states(n):
    for _ in range(n):
        line = GroundLine.from_slope_intercept(RNG.uniform(-3, 3), RNG.uniform(-2, 2),
                                               int(RNG.choice([-1, 1])))
        pose = RNG.uniform([-3, -3, -math.pi], [3, 3, math.pi])
        v, w = RNG.uniform(-2, 2), RNG.uniform(-2, 2)
        yield line, pose, v, w


def random_mount() -> CameraMount:
    return CameraMount(height=RNG.uniform(0.3, 2.0), d=RNG.uniform(0.0, 1.0),
                       phi=RNG.uniform(-math.pi, math.pi), beta=RNG.uniform(-math.pi, math.pi))


def feature_rates_fd(line, pose, v, w, mount, h=1e-6):
    """Central difference of the features along the exact unicycle motion."""
    plus = line_features(*unicycle_step(*pose, v, w, h), line, mount)
    minus = line_features(*unicycle_step(*pose, v, w, -h), line, mount)
    return np.array([(plus[0] - minus[0]) / (2 * h), wrap_angle(plus[1] - minus[1]) / (2 * h)])


@pytest.mark.parametrize("height", [0.5, 1.0, 2.5])
def test_centred_feature_rates_match_finite_differences(height):
    mount = CameraMount(height=height)
    for line, pose, v, w in random_states(300):
        _, theta = line_features(*pose, line, mount)
        predicted = feature_rates(theta, v, w, mount.gamma)
        np.testing.assert_allclose(predicted, feature_rates_fd(line, pose, v, w, mount),
                                   rtol=1e-6, atol=1e-6)


def test_offset_feature_rates_match_finite_differences():
    for line, pose, v, w in random_states(300):
        mount = random_mount()
        _, theta_c = line_features(*pose, line, mount)
        predicted = feature_rates(theta_c, v, w, mount.gamma, mount)
        np.testing.assert_allclose(predicted, feature_rates_fd(line, pose, v, w, mount),
                                   rtol=1e-6, atol=1e-6)


def test_paper_offset_form_is_wrong_where_ours_is_right():
    """
    The paper's h(theta) = gamma d sin(beta + theta - phi) as the L_C entry fails.

    It fails the finite-difference check for a camera mounted ahead of the centre (the
    reason for the deviation listed in docs/conventions.md).
    """
    line = GroundLine.from_slope_intercept(1.0, 0.0)
    pose, v, w = (0.0, -2.0, 0.3), 0.0, 1.0
    mount = CameraMount(height=1.0, d=0.5)
    _, theta_c = line_features(*pose, line, mount)
    fd = feature_rates_fd(line, pose, v, w, mount)
    paper_entry = mount.gamma * mount.d * math.sin(mount.beta + theta_c - mount.phi)
    assert abs(paper_entry * w - fd[0]) > 0.1
    ours = feature_rates(theta_c, v, w, mount.gamma, mount)
    assert ours[0] == pytest.approx(fd[0], abs=1e-6)


def test_rho_acceleration_is_the_time_derivative_of_the_rate():
    """
    Central difference of rho_dot(t) = feature_rates(theta(t), v(t), ...).

    Along a motion with v_dot != 0: v(t) = v0 + a t, w constant.
    """
    h = 1e-6
    for _ in range(300):
        theta, v0, a, w, gamma = RNG.uniform([-math.pi, -2, -2, -2, 0.3], [math.pi, 2, 2, 2, 3])
        plus = feature_rates(theta - w * h, v0 + a * h, w, gamma)[0]
        minus = feature_rates(theta + w * h, v0 - a * h, w, gamma)[0]
        theta_dot = feature_rates(theta, v0, w, gamma)[1]
        assert rho_acceleration(theta, v0, a, theta_dot, gamma) == pytest.approx(
            (plus - minus) / (2 * h), rel=1e-6, abs=1e-6)


def test_virtual_centred_transform_is_exact():
    for line, pose, _, _ in random_states(300):
        mount = random_mount()
        rho_c, theta_c = line_features(*pose, line, mount)
        rho_0, theta_0 = line_features(*pose, line, CameraMount(height=mount.height))
        got = to_virtual_centred(rho_c, theta_c, mount.gamma, mount)
        assert got[0] == pytest.approx(rho_0, abs=1e-9)
        assert wrap_angle(got[1] - theta_0) == pytest.approx(0.0, abs=1e-9)


def test_paper_scenario_initial_features():
    """
    Start (0, -2), yaw 0, line y = x travelled towards +x.

    The line is sqrt(2) m to the robot's left and runs 45 degrees to its left.
    """
    rho, theta = line_features(0.0, -2.0, 0.0, GroundLine.from_slope_intercept(1.0, 0.0),
                               CameraMount(height=1.0))
    assert rho == pytest.approx(math.sqrt(2.0))
    assert theta == pytest.approx(math.pi / 4)
