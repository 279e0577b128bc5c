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
The floors benchmark's "following" method: a frame, then the same floor after a camera motion.

The moved frame's ground truth is the frame's, carried by the motion: a wrong motion (its sign,
its centre, the distortion applied the wrong way) shows as the rotation's or the shift's size in
the errors. While the line is tracked, the tracker alone finds it (nearly always).
"""
from __future__ import annotations

import numpy as np
import pytest

from bench import bench_detector_floors as bench
from visionpf_ros.core.line_detection import DetectorConfig, LineDetector

pytestmark = pytest.mark.slow  # hundreds of benchmark floor frames

YAML = bench.load_yaml_section(bench.ROOT / "config" / "paper.yaml")


def tracked(frame) -> bool:
    """Tell whether the tracker alone finds the line in the moved frame (paper.yaml's set-up)."""
    det = LineDetector(DetectorConfig(camera_height=frame.camera_height))
    intr = bench.intrinsics(frame)
    det.prepare(intr)
    det.process_image(frame.image.tobytes(), frame.width, frame.height, frame.step,
                      frame.encoding, intr, stamp=0.0)
    image, _ = bench.moved_frame(frame)
    return det.process_image(image.tobytes(), frame.width, frame.height, frame.step,
                             frame.encoding, intr, stamp=0.1).tracked


def test_a_moved_frame_keeps_its_ground_truth_and_the_tracker_finds_it() -> None:
    gen = bench.FloorFrames(bench.DEV_SEED)
    single, following = bench.make_detector(bench.ld, YAML), bench.make_follower(bench.ld, YAML)
    checked = distorted = tracked_alone = 0
    for index in range(40):
        frame = gen.frame(index)
        if not frame.has_tape:
            continue
        line, _, _ = single(frame)
        if line is None:
            continue
        angle, offset = bench.errors(line, frame)
        if angle > 0.2 or offset > 0.5:
            continue    # only frames read accurately on their own
        moved_line, _, _ = following(frame)
        assert moved_line is not None, frame.index
        moved_angle, moved_offset = bench.errors(moved_line, frame)
        # the motion is up to 2 deg and 3 px: a wrong one would show in full
        assert moved_angle <= 0.3 and moved_offset <= 0.75, (frame.index, moved_angle,
                                                             moved_offset)
        tracked_alone += tracked(frame)
        checked += 1
        distorted += any(frame.d)
    assert checked >= 20 and distorted >= 2
    # a tracked line that is no longer convincing sends the search on to the whole view
    assert tracked_alone >= 0.9 * checked, (tracked_alone, checked)


def test_the_motion_moves_the_image() -> None:
    frame = bench.FloorFrames(bench.DEV_SEED).frame(0)
    image, motion = bench.moved_frame(frame)
    assert image.shape == frame.image.shape and image.dtype == np.uint8
    rotation = motion[:, :2]
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(2), atol=1e-12)
    assert not np.array_equal(image, frame.image)
    assert np.array_equal(bench.moved_frame(frame)[0], image)    # seeded by the frame
