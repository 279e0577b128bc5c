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

"""The floors benchmark's generator: every seeded camera looks at the floor, and is drawn."""
from __future__ import annotations

import math
import signal

import numpy as np
import pytest

from sim_node import floors


def _camera_of(gen, index: int, deadline_s: int = 30):
    """Draw the frame's camera (not rendering the frame); a generator looping on it fails."""
    def hang(*_):
        raise TimeoutError(f"frame {index}: no camera within {deadline_s} s")
    previous = signal.signal(signal.SIGALRM, hang)
    signal.alarm(deadline_s)
    try:
        return gen.camera(index)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_a_wide_lens_whose_corners_see_the_horizon_is_narrowed_not_looped_on() -> None:
    # seed 12, frame 121: 1280x720, ~115 deg with barrel distortion; straight down, its corner
    # rays were still within 15 deg of the horizon, and the generator tilted it forever
    cam = _camera_of(floors.FloorFrames(12), 121)
    assert cam.tilt == 0.0
    wide = (cam.width / 2.0) / math.tan(math.radians(115.0) / 2.0)
    assert cam.f > wide     # narrowed


@pytest.mark.slow
def test_every_camera_sees_only_the_floor() -> None:
    gen = floors.FloorFrames(12)
    for index in list(range(0, 300, 7)) + [121]:
        cam = _camera_of(gen, index)
        pixels = np.array([[0, 0], [cam.width - 1, 0], [0, cam.height_px - 1],
                           [cam.width - 1, cam.height_px - 1]], float)
        corners = cam.undistort_px(pixels)
        _, _, down = cam.ray_to_floor(corners[:, 0], corners[:, 1])
        # every corner ray at least 15 deg below the horizon
        assert np.all(down / np.sqrt(1 + (corners ** 2).sum(axis=1)) >= 0.26), index
