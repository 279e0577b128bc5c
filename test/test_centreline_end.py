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
The floor pipeline's tape end and centre points, read in the image (detector facade).

A downward camera 1 m up (160 px/m) over a textured floor: a 5 cm tape ending ahead gives
the arc length to its end within a few millimetres wherever the finder's last station falls;
a tape running out of the view (or out of a region of interest) has no end; an arc's centre
points, and so its features, are those of the drawn arc.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.vision.detector import LineDetector
from visionpf_ros.core.vision.config import DetectorConfig

PAPER = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
PX_PER_M = 160.0


def textured_floor(seed: int, texture: float = 25.0) -> np.ndarray:
    """Return a 640 x 480 textured floor (grey 170, blobs of this std, noise 3)."""
    rng = np.random.default_rng(seed)
    blobs = cv2.GaussianBlur(rng.normal(0.0, 1.0, (480, 640)), (0, 0), 4.0)
    image = 170.0 + texture * blobs / blobs.std() + rng.normal(0.0, 3.0, (480, 640))
    return image


def finish(image: np.ndarray) -> np.ndarray:
    return np.clip(image, 0, 255).astype(np.uint8)


def straight_tape(end_ahead_m: float | None, seed: int, offset_m: float = 0.02) -> np.ndarray:
    """Return a frame of a tape along the robot's axis, offset left, ending this far ahead."""
    image = textured_floor(seed)
    u = 319.5 - offset_m * PX_PER_M
    top = 0.0 if end_ahead_m is None else 239.5 - end_ahead_m * PX_PER_M
    mask = np.zeros((480 * 4, 640 * 4), np.uint8)   # drawn at 4x for sub-pixel edges
    x0, x1 = int(round(4 * (u - 4.0 + 0.5))), int(round(4 * (u + 4.0 + 0.5)))
    cv2.rectangle(mask, (x0, int(round(4 * (top + 0.5)))), (x1 - 1, 4 * 480), 255, -1)
    share = cv2.resize(mask.astype(np.float32) / 255.0, (640, 480), interpolation=cv2.INTER_AREA)
    return finish(image * (1.0 - share) + 40.0 * share)


def detector(**config) -> LineDetector:
    d = LineDetector(DetectorConfig(tape_width_m=0.05, camera_height=1.0, **config))
    d.prepare(PAPER)
    return d


SHORT_ON_TEXTURE = pytest.mark.xfail(
    strict=True, reason="finding (issue 28): on this floor texture a tape ending 0.05-0.2 m "
    "ahead scores 0.48-0.49, below min_confidence 0.5, with the calibration of the dev seed's "
    "frames")


@pytest.mark.parametrize("end_ahead_m, seed", [
    (0.05, 1), pytest.param(0.2, 1, marks=SHORT_ON_TEXTURE), (0.45, 1), (0.9, 1),
    pytest.param(0.05, 2, marks=SHORT_ON_TEXTURE), (0.2, 2),   # found by the near search
    (0.45, 2), (0.9, 2)])
def test_a_tape_ending_ahead_gives_the_distance_to_its_end(end_ahead_m, seed) -> None:
    d = detector()
    found = d.process(straight_tape(end_ahead_m, seed), PAPER, 0.0, "rgb")
    assert found.found, found.reason
    assert d.last_curve.end_distance_m == pytest.approx(end_ahead_m, abs=0.005)
    assert d.last_curve.visible_length_m == pytest.approx(end_ahead_m, abs=0.005)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_tape_leaving_the_view_has_no_end(seed) -> None:
    d = detector()
    assert d.process(straight_tape(None, seed), PAPER, 0.0, "rgb").found
    assert math.isinf(d.last_curve.end_distance_m)
    assert d.last_curve.visible_length_m == pytest.approx(1.5, abs=0.05)   # to the top edge


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_tape_leaving_the_region_of_interest_has_no_end(seed) -> None:
    # the middle 240 x 240 px: the tape leaves it 0.75 m ahead and goes on
    d = detector(roi=(200, 120, 240, 240))
    assert d.process(straight_tape(1.2, seed), PAPER, 0.0, "rgb").found
    assert math.isinf(d.last_curve.end_distance_m)


def arc_tape(radius_m: float, seed: int) -> np.ndarray:
    """Return a frame of a left bend of this radius through the optical axis, heading up."""
    image = textured_floor(seed, texture=12.0)
    scale = 4
    mask = np.zeros((480 * scale, 640 * scale), np.uint8)
    # centre of the bend radius_m left of the axis; image left is the robot's left
    cu, cv_ = 319.5 - radius_m * PX_PER_M, 239.5
    cv2.circle(mask, (int(round(scale * (cu + 0.5))), int(round(scale * (cv_ + 0.5)))),
               int(round(scale * radius_m * PX_PER_M)), 255, int(round(scale * 8.0)))
    share = cv2.resize(mask.astype(np.float32) / 255.0, (640, 480), interpolation=cv2.INTER_AREA)
    return finish(image * (1.0 - share) + 40.0 * share)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_bend_in_a_region_of_interest_gives_its_curvature_and_the_robot_on_it(seed) -> None:
    # a 1 m bend seen over 1.5 m: a quarter turn, which the finder's quartic follows to a
    # few mm; the features come from the centre points re-measured between the edges
    d = detector(roi=(200, 120, 240, 240))
    found = d.process(arc_tape(1.0, seed), PAPER, 0.0, "rgb")
    assert found.found, found.reason
    curve = d.last_curve
    assert curve.rho == pytest.approx(0.0, abs=0.0015)
    assert curve.theta == pytest.approx(0.0, abs=0.01)
    assert curve.kappa == pytest.approx(1.0, rel=0.05)
