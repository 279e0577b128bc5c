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
The renderer's per-process caches (floor geometry, texture, noise bank) change no pixel.

A sweep builds one renderer per run; the second renderer of a configuration takes the first
one's arrays. Its frames, noise sequence included, must be those of the first, whatever was
rendered in between.
"""
from __future__ import annotations

import numpy as np
import pytest

from sim_node.render import FloorAppearance, FloorRenderer
from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, GroundLine

CAMERA = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
LINE = GroundLine(0.0, 0.0, 0.3)
POSES = [(0.3 * i - 2.0, 0.1 * i - 0.5, 0.4 * i - 3.0) for i in range(12)]


def frames(seed: int, encoding: str = "mono8") -> list[np.ndarray]:
    renderer = FloorRenderer(CAMERA, CameraMount(), LINE,
                             FloorAppearance(seed=seed, tile_size=0.5), encoding)
    return [renderer.render(*pose) for pose in POSES]


@pytest.mark.parametrize("encoding", ["mono8", "bgr8"])
def test_a_configuration_seen_before_renders_the_same_frames(encoding: str) -> None:
    first = frames(101, encoding)
    other = frames(102, encoding)  # another seed in between
    again = frames(101, encoding)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    assert not any(np.array_equal(a, b) for a, b in zip(first, other))


def test_returned_frames_are_not_reused_buffers() -> None:
    renderer = FloorRenderer(CAMERA, CameraMount(), LINE)
    image = renderer.render(*POSES[0])
    kept = image.copy()
    renderer.render(*POSES[5])
    assert np.array_equal(image, kept)
