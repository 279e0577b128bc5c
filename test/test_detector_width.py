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
Scale invariance: the tape is found at its own width, whatever width is expected.

The expected width (tape_width_m seen from camera_height) orders the search and tightens the
evidence, never gates it: a wrong camera_height (2.5x either way), a tape five times wider than
expected, a low camera's tape beside floor structure are found and measured at their own width;
a seam narrower than any tape the finder looks for is no line; the width learned while tracking
tells the camera height, and a frame without a line leaves no tracking behind.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from _detector_helpers import (PAPER_INTRINSICS, PX_PER_UNIT, angle_error, pose_for_features,
                               render, true_features)
from sim_node.floors import FloorFrames
from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.line_detection import DetectorConfig, LineDetector

# the paper camera (f = 160 px) 1 m above a 0.05 m tape: 8 px; these heights expect 20 and 3.2 px
TOO_LOW = 0.4     # the tape is 2.5x narrower than expected
TOO_HIGH = 2.5    # the tape is 2.5x wider than expected


def finding(reason: str):
    """Mark a check the floor pipeline fails today (issue 28): it must start to pass."""
    return pytest.mark.xfail(strict=True, reason=f"floor pipeline finding (issue 28): {reason}")


def _errors(result, pose) -> tuple[float, float]:
    rho, theta = true_features(*pose)
    return abs(result.rho - rho) * PX_PER_UNIT, math.degrees(angle_error(result.theta, theta))


def _poses():
    return [pose_for_features(rho, theta) for rho, theta in
            ((0.1, 0.3), (-0.4, -0.7), (0.6, 1.2), (-0.2, 2.6))]


@pytest.mark.parametrize("height", [TOO_LOW, TOO_HIGH])
def test_a_tape_wider_or_narrower_than_expected_is_found_at_its_width(height: float) -> None:
    for i, pose in enumerate(_poses()):
        theta = true_features(*pose)[1]
        img = render(*pose, "default", seed=70 + i)   # the same frames whatever ran before
        det = LineDetector(DetectorConfig(camera_height=height, forward_direction=theta))
        result = det.process(img, PAPER_INTRINSICS)
        assert result.found, (height, pose, result.reason)
        assert result.confidence >= 0.8, (height, result.confidence)
        assert abs(result.width_px - 8.0) < 1.5, result.width_px   # measured at its width
        rho_px, theta_deg = _errors(result, pose)
        assert rho_px < 0.3 and theta_deg < 0.1, (height, rho_px, theta_deg)


def _wide_tape_reads(first_seed: int):
    """
    Yield (detector, frame, pose, cold read) of a 0.25 m tape, 40 px: 5x the 8 px expected.

    A floor and noise of its own per frame: the same frames whatever ran before.
    """
    for i, pose in enumerate(_poses()):
        theta = true_features(*pose)[1]
        img = render(*pose, "moderate", tape_width=0.25, seed=first_seed + i)
        det = LineDetector(DetectorConfig(forward_direction=theta))
        yield det, img, pose, det.process(img, PAPER_INTRINSICS, stamp=0.0)


def test_a_tape_far_wider_than_expected_is_found_and_tracked_at_its_width() -> None:
    for det, img, pose, result in _wide_tape_reads(50):
        assert result.found, (pose, result.reason)
        assert result.confidence >= 0.75, result.confidence
        assert abs(result.width_px - 40.0) < 4.0, result.width_px
        rho_px, theta_deg = _errors(result, pose)
        assert rho_px < 1.0 and theta_deg < 0.2, (pose, rho_px, theta_deg)  # precision: below
        nxt = det.process(img, PAPER_INTRINSICS, stamp=0.1)   # tracked at its width
        assert nxt.found and abs(nxt.width_px - 40.0) < 4.0, nxt.reason
        rho_px, theta_deg = _errors(nxt, pose)
        assert rho_px < 1.0 and theta_deg < 0.5, (pose, rho_px, theta_deg)  # precision: below


@finding("a 40 px tape is found up to 0.84 px off in rho; tracked, 0.24 deg off, and the same "
         "frame reads up to 0.63 px and 0.15 deg from its cold read")
def test_a_tape_far_wider_than_expected_is_read_within_half_a_pixel() -> None:
    for det, img, pose, result in _wide_tape_reads(60):
        rho_px, theta_deg = _errors(result, pose)
        assert rho_px < 0.5 and theta_deg < 0.2, (pose, rho_px, theta_deg)
        nxt = det.process(img, PAPER_INTRINSICS, stamp=0.1)   # tracked: the same line
        assert _errors(nxt, pose)[1] < 0.2
        assert abs(nxt.rho - result.rho) * PX_PER_UNIT < 0.3
        assert math.degrees(angle_error(nxt.theta, result.theta)) < 0.1


def _tape_and_seam(seed: int, tape_value: int, seam_value: int) -> np.ndarray:
    """Draw a 40 px tape (5x the 8 px expected) and a 6 px line beside it on a plain floor."""
    rng = np.random.default_rng(seed)
    img = np.clip(rng.normal(170.0, 4.0, (480, 640)), 0, 255).astype(np.uint8)
    cv2.line(img, (420, -10), (380, 490), tape_value, 40)
    cv2.line(img, (150, -10), (210, 490), seam_value, 6)
    return img


def _column_at(result, rows=(0.0, 479.0)) -> list[float]:
    (u0, v0), (u1, v1) = sorted(result.endpoints_px, key=lambda p: p[1])
    return [u0 + (v - v0) * (u1 - u0) / (v1 - v0) for v in rows]


@pytest.mark.parametrize("seed", range(3))
@finding("the faint 6 px seam (contrast 50) is taken over the 40 px tape (contrast 110)")
def test_a_wide_tape_beside_a_faint_seam_is_the_line(seed: int) -> None:
    result = LineDetector(DetectorConfig()).process(_tape_and_seam(seed, 60, 120),
                                                    PAPER_INTRINSICS)
    assert result.found and result.confidence >= 0.9, result.reason
    assert abs(result.width_px - 40.0) < 4.0, result.width_px
    assert np.allclose(_column_at(result), (419.2, 380.9), atol=1.5)   # the tape's centreline


@pytest.mark.parametrize("seed", range(3))
def test_a_dark_narrow_tape_beside_a_faint_wide_band_is_the_line(seed: int) -> None:
    kept = LineDetector(DetectorConfig()).process(_tape_and_seam(seed, 130, 60), PAPER_INTRINSICS)
    assert kept.found and kept.width_px < 10.0, kept.width_px
    assert np.allclose(_column_at(kept), (150.6, 209.4), atol=1.5)


@pytest.mark.slow
@pytest.mark.parametrize("seed, index", [(11, 284), (1, 45), (13, 166)])
def test_a_low_cameras_tape_beside_floor_structure_is_found_without_the_height(
        seed: int, index: int) -> None:
    # benchmark frames of cameras at 0.28-0.34 m read with paper.yaml's 1 m: a mono8 tile floor
    # (a 4 px grout line beside a 24 px tape), a light tape on vinyl, a yellow tape on tiles
    from bench import bench_detector_floors as bench

    frame = FloorFrames(seed).frame(index)
    intr = CameraIntrinsics.from_camera_info(frame.width, frame.height, frame.k, frame.d)
    det = LineDetector(DetectorConfig(camera_height=1.0))
    m = det.process_image(frame.image.tobytes(), frame.width, frame.height, frame.step,
                          frame.encoding, intr)
    assert m.found, m.reason
    ang, off = bench.errors(bench.features_to_line(m.rho, m.theta, frame), frame)
    assert ang <= bench.HIT_DEG and off <= bench.HIT_PX, (ang, off)
    assert m.width_px > 2.0 * frame.tape_width_px / 3.0, m.width_px


def _floor(rng: np.random.Generator) -> np.ndarray:
    return np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255).astype(np.uint8)


def test_a_seam_narrower_than_any_tape_is_no_line_whatever_width_is_told() -> None:
    rng = np.random.default_rng(7)
    seam = _floor(rng)
    seam[:, 319:321] = 60      # 2 px: below the narrowest tape looked for (3 px)
    grout = _floor(rng)
    for c in (100, 300, 500):       # a tile grid: vertical and horizontal joints
        grout[:, c:c + 2] = 90
    for r in (120, 320):
        grout[r:r + 2, :] = 90
    for cfg in (DetectorConfig(camera_height=0.5), DetectorConfig(tape_width_px=2.0)):
        assert not LineDetector(cfg).process(seam, PAPER_INTRINSICS).found, cfg
        assert not LineDetector(cfg).process(grout, PAPER_INTRINSICS).found, cfg
    # a 4 px line is a tape
    tape = _floor(rng)
    tape[:, 318:322] = 60
    m = LineDetector(DetectorConfig(camera_height=0.5)).process(tape, PAPER_INTRINSICS)
    assert m.found and abs(m.rho * PX_PER_UNIT) < 0.5, m.reason


def test_the_tracked_tape_tells_the_camera_height() -> None:
    # the paper camera is 1 m up; told 2.5 m (the tape 2.5x wider than expected) or 0.4 m
    frames = [render(*pose_for_features(0.1 + 0.01 * i, 0.3), "default") for i in range(2)]
    for told in (TOO_HIGH, TOO_LOW):
        det = LineDetector(DetectorConfig(camera_height=told, forward_direction=0.3))
        assert det.camera_height_hint() is None      # nothing tracked yet
        assert det.process(frames[0], PAPER_INTRINSICS, stamp=0.0).found
        assert det.camera_height_hint() == pytest.approx(1.0, rel=0.06), told
        assert det.process(frames[1], PAPER_INTRINSICS, stamp=0.1).found
        assert det.camera_height_hint() == pytest.approx(1.0, rel=0.06), told
        det.reset()
        assert det.camera_height_hint() is None
    # the right height, or a width in pixels: the same camera height (no advice follows)
    right = LineDetector(DetectorConfig(forward_direction=0.3))
    assert right.process(frames[0], PAPER_INTRINSICS, stamp=0.0).found
    assert right.camera_height_hint() == pytest.approx(1.0, rel=0.06)


def test_a_narrow_tape_reads_as_precisely_as_the_paper_tape() -> None:
    # 0.035 m tape, 1 m below the paper camera: 5.6 px
    for pose in _poses():
        theta = true_features(*pose)[1]
        img = render(*pose, "moderate", tape_width=0.035)
        det = LineDetector(DetectorConfig(tape_width_m=0.035, forward_direction=theta))
        result = det.process(img, PAPER_INTRINSICS)
        assert result.found, (pose, result.reason)   # confidence >= 0.9: below
        rho_px, theta_deg = _errors(result, pose)
        assert rho_px < 0.3 and theta_deg < 0.1, (pose, rho_px, theta_deg)


def test_clear_tapes_of_any_width_score_at_least_0_9() -> None:
    wide = LineDetector(DetectorConfig()).process(_tape_and_seam(0, 60, 120), PAPER_INTRINSICS)
    pose = _poses()[0]
    narrow = LineDetector(DetectorConfig(tape_width_m=0.035, forward_direction=0.3)).process(
        render(*pose, "moderate", tape_width=0.035), PAPER_INTRINSICS)
    assert wide.confidence >= 0.9 and narrow.confidence >= 0.9, (wide.confidence,
                                                                 narrow.confidence)


@pytest.mark.slow
def test_a_frame_without_a_line_leaves_no_tracking_behind() -> None:
    # benchmark frames read with paper.yaml's 1 m camera height: after each frame the detector
    # rejects (no line), the next frames read as with a fresh detector
    gen = FloorFrames(7)
    frames = [gen.frame(i) for i in range(40)]

    def read(det, frame, stamp):
        intr = CameraIntrinsics.from_camera_info(frame.width, frame.height, frame.k, frame.d)
        return det.process_image(frame.image.tobytes(), frame.width, frame.height, frame.step,
                                 frame.encoding, intr, stamp=stamp)

    rejected = [f for f in frames if not read(LineDetector(), f, 0.0).found][:4]
    assert len(rejected) >= 2
    for frame in rejected:
        for nxt in frames[:6]:
            det = LineDetector()
            assert not read(det, frame, 0.0).found
            after, fresh = read(det, nxt, 0.1), read(LineDetector(), nxt, 0.1)
            assert (after.found, after.rho, after.theta) == (fresh.found, fresh.rho,
                                                             fresh.theta), (frame.index,
                                                                            nxt.index)
