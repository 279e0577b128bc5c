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
validate_camera_info: which sensor_msgs/CameraInfo calibrations the pin-hole model can use.

From the message's plain fields (no ROS), each rejection naming its problem.
"""
from __future__ import annotations

import math

import pytest

from visionpf_ros.core.geometry.camera import (SUPPORTED_DISTORTION_MODELS, CameraIntrinsics,
                                               validate_camera_info)

K = (160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0)
D5 = (-0.02, 0.001, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("model", SUPPORTED_DISTORTION_MODELS)
def test_supported_models_give_the_intrinsics_of_k_and_d(model: str) -> None:
    d = D5 + (0.0, 0.0, 0.0) if model == "rational_polynomial" else D5
    intrinsics = validate_camera_info(640, 480, K, d, model)
    assert intrinsics == CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5, d)
    assert intrinsics == CameraIntrinsics.from_camera_info(640, 480, K, d)


def test_an_unknown_model_is_fine_without_coefficients() -> None:
    assert not validate_camera_info(640, 480, K, (0.0,) * 4, "equidistant").has_distortion
    assert validate_camera_info(640, 480, K, (), "").distortion == ()


def test_binning_one_is_no_binning() -> None:
    assert validate_camera_info(640, 480, K, D5, "plumb_bob", binning_x=1, binning_y=1) == \
        CameraIntrinsics.from_camera_info(640, 480, K, D5)


@pytest.mark.parametrize("fields, match", [
    (dict(d=(0.1, 0.0, 0.0, 0.0), distortion_model="equidistant"),
     "unsupported distortion model 'equidistant'"),
    (dict(d=(math.nan,), distortion_model="fisheye"), "unsupported distortion model 'fisheye'"),
    (dict(binning_x=2), "binning/roi is not supported"),
    (dict(binning_y=4), "binning/roi is not supported"),
    (dict(roi_width=320), "binning/roi is not supported"),
    (dict(roi_height=240), "binning/roi is not supported"),
    (dict(k=K[:8]), "K must have 9 elements, got 8"),
    (dict(k=(0.0,) * 9), "fx must be > 0"),
    (dict(k=(160.0, 0.0, 319.5, 0.0, -1.0, 239.5, 0.0, 0.0, 1.0)), "fy must be > 0"),
    (dict(k=(160.0, 0.0, math.nan, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0)), "cx must be finite"),
    (dict(d=(math.inf, 0.0, 0.0, 0.0, 0.0)), r"distortion\[0\] must be finite"),
    (dict(width=0), "image size must be positive"),
    # lengths OpenCV would reject with an assertion of its own
    (dict(d=(-0.1, 0.01, 0.0)), "D has 3 coefficients; a distortion model takes 4, 5, 8"),
    (dict(d=(-0.1, 0.01, 0.0, 0.0, 0.0, 0.0)), "D has 6 coefficients"),
])
def test_unusable_calibrations_name_the_problem(fields: dict, match: str) -> None:
    values = dict(width=640, height=480, k=K, d=D5, distortion_model="plumb_bob")
    values.update(fields)
    with pytest.raises(ValueError, match=match):
        validate_camera_info(**values)
