"""The interaction matrix (eq. 3-4, and its offset-camera form) against finite differences
of the camera model's projection, over many random robot states and camera mounts."""
import math

import numpy as np
import pytest

from visionpf_ros.core.camera import CameraMount, GroundLine, line_features, wrap_angle
from visionpf_ros.core.interaction import (from_virtual_centred, interaction_matrix,
                                           to_virtual_centred)
from visionpf_ros.core.plant import unicycle_step

RNG = np.random.default_rng(20031)


def random_states(n):
    for _ in range(n):
        line = GroundLine.from_slope_intercept(RNG.uniform(-3, 3), RNG.uniform(-2, 2),
                                               int(RNG.choice([-1, 1])))
        pose = RNG.uniform([-3, -3, -math.pi], [3, 3, math.pi])
        v, w = RNG.uniform(-2, 2), RNG.uniform(-2, 2)
        yield line, pose, v, w


def feature_rates_fd(line, pose, v, w, mount, h=1e-6):
    """Central difference of the features along the exact unicycle motion."""
    plus = line_features(*unicycle_step(*pose, v, w, h), line, mount)
    minus = line_features(*unicycle_step(*pose, v, w, -h), line, mount)
    return np.array([(plus[0] - minus[0]) / (2 * h), wrap_angle(plus[1] - minus[1]) / (2 * h)])


@pytest.mark.parametrize("height", [0.5, 1.0, 2.5])
def test_centred_interaction_matrix_matches_finite_differences(height):
    mount = CameraMount(height=height)
    for line, pose, v, w in random_states(300):
        _, theta = line_features(*pose, line, mount)
        predicted = interaction_matrix(theta, mount.gamma) @ np.array([v, w])
        np.testing.assert_allclose(predicted, feature_rates_fd(line, pose, v, w, mount),
                                   rtol=1e-6, atol=1e-6)


def test_offset_interaction_matrix_matches_finite_differences():
    for line, pose, v, w in random_states(300):
        mount = CameraMount(height=RNG.uniform(0.3, 2.0), d=RNG.uniform(0.0, 1.0),
                            phi=RNG.uniform(-math.pi, math.pi), beta=RNG.uniform(-math.pi, math.pi))
        _, theta_c = line_features(*pose, line, mount)
        predicted = interaction_matrix(theta_c, mount.gamma, mount) @ np.array([v, w])
        np.testing.assert_allclose(predicted, feature_rates_fd(line, pose, v, w, mount),
                                   rtol=1e-6, atol=1e-6)


def test_paper_offset_form_is_wrong_where_ours_is_right():
    """The paper's h(theta) = gamma d sin(beta + theta - phi) as the L_C entry fails the
    finite-difference check for a camera mounted ahead of the centre (the reason for the
    deviation listed in docs/conventions.md)."""
    line = GroundLine.from_slope_intercept(1.0, 0.0)
    pose, v, w = (0.0, -2.0, 0.3), 0.0, 1.0
    mount = CameraMount(height=1.0, d=0.5)
    _, theta_c = line_features(*pose, line, mount)
    fd = feature_rates_fd(line, pose, v, w, mount)
    paper_entry = mount.gamma * mount.d * math.sin(mount.beta + theta_c - mount.phi)
    assert abs(paper_entry * w - fd[0]) > 0.1
    ours = interaction_matrix(theta_c, mount.gamma, mount) @ np.array([v, w])
    assert ours[0] == pytest.approx(fd[0], abs=1e-6)


def test_virtual_centred_transform_is_exact_and_invertible():
    for line, pose, _, _ in random_states(300):
        mount = CameraMount(height=RNG.uniform(0.3, 2.0), d=RNG.uniform(0.0, 1.0),
                            phi=RNG.uniform(-math.pi, math.pi), beta=RNG.uniform(-math.pi, math.pi))
        rho_c, theta_c = line_features(*pose, line, mount)
        rho_0, theta_0 = line_features(*pose, line, CameraMount(height=mount.height))
        got = to_virtual_centred(rho_c, theta_c, mount.gamma, mount)
        assert got[0] == pytest.approx(rho_0, abs=1e-9)
        assert wrap_angle(got[1] - theta_0) == pytest.approx(0.0, abs=1e-9)
        back = from_virtual_centred(*got, mount.gamma, mount)
        assert back[0] == pytest.approx(rho_c, abs=1e-9)
        assert wrap_angle(back[1] - theta_c) == pytest.approx(0.0, abs=1e-9)


def test_paper_scenario_initial_features():
    """Start (0, -2), yaw 0, line y = x travelled towards +x: the line is sqrt(2) m to the
    robot's left and runs 45 degrees to its left."""
    rho, theta = line_features(0.0, -2.0, 0.0, GroundLine.from_slope_intercept(1.0, 0.0),
                               CameraMount(height=1.0))
    assert rho == pytest.approx(math.sqrt(2.0))
    assert theta == pytest.approx(math.pi / 4)
