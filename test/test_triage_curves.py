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


"""The curved-tape triage compares a tilted frame's true path where its told mount puts it."""

import math
from types import SimpleNamespace

import numpy as np

from bench import triage_curves as triage


def _frame(groups: tuple[str, ...]) -> SimpleNamespace:
    """Return a tilted 640 x 480 frame's mount fields: told 0.20 m, 35 deg; true 0.21 m, 36."""
    mount = dict(camera_height=0.20, camera_d=0.1, camera_phi=0.0, camera_beta=0.0,
                 camera_pitch=math.radians(35.0), camera_roll=0.0, virtual_camera_height=1.0)
    k = [500.0, 0.0, 319.5, 0.0, 500.0, 239.5, 0.0, 0.0, 1.0]
    return SimpleNamespace(tilted=True, groups=("all", "mount:tilted") + groups, mount=mount,
                           camera_height=0.21, info=dict(tilt_deg=90.0 - 36.0),
                           width=640, height=480, k=k, d=[0.0] * 5)


def test_a_mount_off_frames_path_is_where_the_told_mount_sees_its_pixels():
    frame = _frame(("mount:off",))
    path = np.column_stack((np.linspace(0.25, 0.8, 12), np.linspace(-0.05, 0.1, 12)))
    seen = triage.as_told(frame, path)
    true_px, _ = triage._true_projection(frame).ground_to_normalized_points(path)
    told_px, _ = triage.projection_of(frame).ground_to_normalized_points(seen)
    np.testing.assert_allclose(told_px, true_px, atol=1e-9)
    # 1 deg and 1 cm move the far end by more than half a 2 cm tape's width (the triage's
    # "wrong tape" distance), the near end by less
    moved = np.hypot(*(seen - path).T)
    assert moved[-1] > 0.01 > moved[0]


def test_a_frame_whose_mount_is_as_told_keeps_its_path():
    frame = _frame(("mount:as told",))
    path = np.column_stack((np.linspace(0.25, 0.8, 12), np.zeros(12)))
    assert triage.as_told(frame, path) is path
    seen = triage.as_told(_frame(("mount:off",)), path)
    assert not np.allclose(seen, path, atol=1e-3)


def test_a_downward_frames_path_is_placed_on_its_reference_point_and_tangent():
    # an arc on the floor; the camera's tilt turns its image by 1 deg and moves it by 0.03
    s = np.linspace(-0.4, 0.4, 1601)
    floor = np.column_stack((0.5 * np.sin(s / 0.5), 0.5 * (1 - np.cos(s / 0.5)) - 0.02))
    turn, shift = math.radians(1.0), np.array([0.03, -0.01])
    rot = np.array([[math.cos(turn), math.sin(turn)], [-math.sin(turn), math.cos(turn)]])
    image = floor @ rot + shift
    i = int(np.argmin(np.hypot(*image.T)))   # the reference point: nearest the optical axis
    tangent = image[i + 1] - image[i - 1]
    theta = math.atan2(tangent[1], tangent[0])
    rho = -math.sin(theta) * image[i, 0] + math.cos(theta) * image[i, 1]
    truth = SimpleNamespace(path_m=floor, gamma=1.0, reference_m=tuple(floor[i]), rho=rho,
                            theta=theta)
    frame = SimpleNamespace(tilted=False, groups=("all", "mount:downward"), truth=truth)
    seen = triage._seen_path(frame)
    assert np.max(np.hypot(*(seen - image).T)) < 1e-3
    assert np.max(np.hypot(*(floor - image).T)) > 0.02   # what the floor path alone would be


def test_the_coverage_errors_are_signed_as_the_covariance_and_sized_as_the_hit_test():
    # a virtual camera's truth; reported features off by +1 deg and +4 mm along the normal
    truth = SimpleNamespace(theta=0.3, rho=0.05, gamma=1.0, camera="virtual")
    frame = SimpleNamespace(truth=truth, k=[500.0] + [0.0] * 8)
    for d_theta, d_rho in ((math.radians(1.0), 0.004), (-math.radians(1.0), -0.004)):
        theta = truth.theta + d_theta
        rho = truth.rho * math.cos(d_theta) + d_rho
        e_rho, e_theta = triage.signed_errors(rho, theta, frame)
        ang, off = triage.feature_errors(rho, theta, frame)
        assert math.isclose(e_theta, d_theta) and math.isclose(abs(math.degrees(e_theta)), ang)
        assert math.isclose(abs(e_rho), off) and math.copysign(1.0, e_rho) == math.copysign(
            1.0, d_rho)
