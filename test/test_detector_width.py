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
Tape width search: the tape is found when the expected width is off.

A wrong or unset camera_height (expected width off by 2.5x either way) still finds the tape, a
seam or a grout line much narrower than the tape is still no line, and the width learned for the
tracked tape is forgotten with the tracking.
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
from visionpf_ros.core.vision.line_detection import detector, DetectorConfig, LineDetector

# the paper camera (f = 160 px) 1 m above a 0.05 m tape: 8 px; these heights expect 20 and 3.2 px
TOO_LOW = 0.4     # the tape is 2.5x narrower than expected
TOO_HIGH = 2.5    # the tape is 2.5x wider than expected


def _errors(result, pose) -> tuple[float, float]:
    rho, theta = true_features(*pose)
    return abs(result.rho - rho) * PX_PER_UNIT, math.degrees(angle_error(result.theta, theta))


def _poses():
    return [pose_for_features(rho, theta) for rho, theta in
            ((0.1, 0.3), (-0.4, -0.7), (0.6, 1.2), (-0.2, 2.6))]


def test_a_tape_wider_or_narrower_than_expected_is_found_with_a_sane_confidence() -> None:
    for height in (TOO_LOW, TOO_HIGH):
        expected = DetectorConfig(camera_height=height).tape_width_in_pixels(PAPER_INTRINSICS)
        assert abs(math.log(8.0 / expected)) == pytest.approx(math.log(2.5))
        for pose in _poses():
            theta = true_features(*pose)[1]
            img = render(*pose, "default")
            det = LineDetector(DetectorConfig(camera_height=height, forward_direction=theta))
            result = det.process(img, PAPER_INTRINSICS)
            assert result.found, (height, pose, result.reason)
            assert result.confidence >= 0.8, (height, result.confidence)
            assert abs(result.width_px - 8.0) < 1.5, result.width_px   # measured at its width
            rho_px, theta_deg = _errors(result, pose)
            assert rho_px < 0.3 and theta_deg < 0.1, (height, rho_px, theta_deg)
            # without the search the expected width decides: no line
            off = LineDetector(DetectorConfig(camera_height=height, forward_direction=theta,
                                              tape_width_search=False))
            assert not off.process(img, PAPER_INTRINSICS).found


@pytest.mark.slow
def test_a_convincing_line_off_the_width_ends_the_first_search_at_once(monkeypatch) -> None:
    # A colour frame with the camera height off by 2.5x: the grey channel's line measures its
    # width, the second look confirms it there, and the other 5-6 hypotheses (chroma, runners-up,
    # the colour projection) are not searched at a width that is not the tape's.
    def read(height: float, pose) -> tuple:
        img = render(*pose, "default", encoding="bgr8")
        det = LineDetector(DetectorConfig(camera_height=height,
                                          forward_direction=true_features(*pose)[1]))
        return det.process(img, PAPER_INTRINSICS, channel_order="bgr"), det

    for height in (TOO_LOW, TOO_HIGH):
        counts = []
        for pose in _poses():
            result, det = read(height, pose)
            assert result.found and result.confidence >= 0.9, (height, result.reason)
            rho_px, theta_deg = _errors(result, pose)
            assert rho_px < 0.3 and theta_deg < 0.1, (height, rho_px, theta_deg)
            assert det.camera_height_hint() == pytest.approx(1.0, rel=0.06)
            counts.append(result.hypotheses)
        # grey dark and light at the expected width, then dark at its own (a line too faint to
        # be sure of at the expected width waits for the end of the first search); a line
        # narrower than expected then has the rung's two grey hypotheses look for a wider tape
        first = 3 if height == TOO_HIGH else 5
        assert counts.count(first) >= 3, (height, counts)
        monkeypatch.setattr(detector, "_EARLY_LOG_CNR", math.inf)
        late = [read(height, pose)[0] for pose in _poses()]
        monkeypatch.undo()
        assert all(r.found and r.hypotheses >= 7 for r in late), [r.hypotheses for r in late]


def test_a_tape_far_wider_than_expected_is_found_from_the_wide_rung(monkeypatch) -> None:
    # a 0.25 m tape seen by the paper camera 1 m up is 40 px: 5x the 8 px expected, out of the
    # first search's 1/3-3x; the search again from 3x (24 px) finds it and measures it
    for pose in _poses():
        theta = true_features(*pose)[1]
        img = render(*pose, "moderate", tape_width=0.25)
        det = LineDetector(DetectorConfig(forward_direction=theta))
        result = det.process(img, PAPER_INTRINSICS, stamp=0.0)
        assert result.found, (pose, result.reason)
        assert result.confidence >= 0.75, result.confidence
        assert abs(result.width_px - 40.0) < 4.0, result.width_px
        rho_px, theta_deg = _errors(result, pose)
        assert rho_px < 0.5 and theta_deg < 0.2, (pose, rho_px, theta_deg)
        # tracked: straight at the width learned there, without the expected width's search
        nxt = det.process(img, PAPER_INTRINSICS, stamp=0.1)
        assert nxt.found and nxt.hypotheses < result.hypotheses, (nxt.hypotheses, nxt.reason)
        assert (nxt.rho, nxt.theta) == pytest.approx((result.rho, result.theta), abs=1e-6)
    # without the rung the expected width decides: no line
    monkeypatch.setattr(detector, "_WIDE_RUNG", 1.0)
    assert not LineDetector(DetectorConfig(forward_direction=theta)).process(
        img, PAPER_INTRINSICS).found


def _tape_and_seam(seed: int, tape_value: int, seam_value: int) -> np.ndarray:
    """Draw a 40 px tape (5x the 8 px expected) and a 6 px line beside it on a plain floor."""
    rng = np.random.default_rng(seed)
    img = np.clip(rng.normal(170.0, 4.0, (480, 640)), 0, 255).astype(np.uint8)
    cv2.line(img, (420, -10), (380, 490), tape_value, 40)
    cv2.line(img, (150, -10), (210, 490), seam_value, 6)
    return img


def test_a_seam_beside_a_tape_far_wider_than_expected_gives_way_to_the_tape(monkeypatch) -> None:
    # the camera far lower than camera_height: the flattening square at the expected width
    # removes the tape, the seam beside it is a convincing line; the rung finds the tape
    for seed in range(3):
        img = _tape_and_seam(seed, 60, 120)
        result = LineDetector(DetectorConfig()).process(img, PAPER_INTRINSICS)
        assert result.found and result.confidence >= 0.9, result.reason
        assert abs(result.width_px - 40.0) < 4.0, result.width_px
        (u0, v0), (u1, v1) = sorted(result.endpoints_px, key=lambda p: p[1])
        at = [u0 + (v - v0) * (u1 - u0) / (v1 - v0) for v in (0.0, 479.0)]
        assert np.allclose(at, (419.2, 380.9), atol=1.5), at   # the tape's centreline
        # a strong narrow tape stays the line beside a fainter wide band, examined once: the
        # rung skips its candidates
        det = LineDetector(DetectorConfig())
        examined: list = []
        det.evidence_hook = lambda centre, direction, _: examined.append((centre, direction))
        kept = det.process(_tape_and_seam(seed, 130, 60), PAPER_INTRINSICS)
        assert kept.found and kept.width_px < 10.0, kept.width_px
        normal = np.array([-500.0, 60.0]) / math.hypot(500.0, 60.0)   # the narrow line's
        on_it = [abs((c - (150.0, -10.0)) @ normal) < 3.0 and abs(d @ normal) < 0.05
                 for c, d in examined]
        assert sum(on_it) == 1, (len(examined), on_it)
    monkeypatch.setattr(detector, "_WIDER_TRIGGER", 0.0)
    seam = LineDetector(DetectorConfig()).process(img, PAPER_INTRINSICS)
    assert seam.found and seam.width_px < 10.0, seam.width_px


@pytest.mark.slow
@pytest.mark.parametrize("seed, index, colour", [(11, 284, False), (1, 45, True),
                                                 (13, 166, True)])
def test_a_low_cameras_tape_beside_floor_structure_is_found_without_the_height(
        monkeypatch, seed, index, colour) -> None:
    # benchmark frames of cameras at 0.28-0.34 m read with paper.yaml's 1 m: a mono8 tile floor
    # (a 4 px grout line at 0.99 beside a 24 px tape), a light tape on vinyl (a 0.53 line), a
    # yellow tape on tiles (a 3 px grout line at 0.89, the tape faint in the grey image)
    from bench import bench_detector_floors as bench

    frame = FloorFrames(seed).frame(index)
    intr = CameraIntrinsics.from_camera_info(frame.width, frame.height, frame.k, frame.d)

    def read():
        det = LineDetector(DetectorConfig(camera_height=1.0))
        m = det.process_image(frame.image.tobytes(), frame.width, frame.height, frame.step,
                              frame.encoding, intr)
        assert m.found, m.reason
        ang, off = bench.errors(bench.features_to_line(m.rho, m.theta, frame), frame)
        return ang <= bench.HIT_DEG and off <= bench.HIT_PX, m

    hit, line = read()
    assert hit and line.width_px > 2.0 * frame.tape_width_px / 3.0, line.width_px
    if colour:      # the rung's grey hypotheses alone do not see it
        monkeypatch.setattr(detector, "_WIDER_CHROMA_BELOW", 0.0)
        assert not read()[0]
        monkeypatch.undo()
    monkeypatch.setattr(detector, "_WIDER_TRIGGER", 0.0)
    hit, narrow = read()
    assert not hit and narrow.width_px < 0.4 * frame.tape_width_px, narrow.width_px


def test_the_right_width_needs_no_second_pass() -> None:
    pose = _poses()[0]
    result = LineDetector(DetectorConfig(forward_direction=0.3)).process(
        render(*pose, "default"), PAPER_INTRINSICS)
    # mono8 with polarity auto: the dark hypothesis at 8 px, conclusive; nothing else tried
    assert result.found and result.hypotheses == 1


def _floor(rng: np.random.Generator) -> np.ndarray:
    return np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255).astype(np.uint8)


def test_a_seam_much_narrower_than_the_tape_is_still_no_line() -> None:
    rng = np.random.default_rng(7)
    # camera_height 0.5 m: a 16 px tape expected; seams and grout lines of 2 px (1/8)
    cfg = DetectorConfig(camera_height=0.5)
    assert cfg.tape_width_in_pixels(PAPER_INTRINSICS) == 16.0
    seam = _floor(rng)
    seam[:, 319:321] = 60
    assert not LineDetector(cfg).process(seam, PAPER_INTRINSICS).found
    grout = _floor(rng)
    for c in (100, 300, 500):       # a tile grid: vertical and horizontal joints
        grout[:, c:c + 2] = 90
    for r in (120, 320):
        grout[r:r + 2, :] = 90
    assert not LineDetector(cfg).process(grout, PAPER_INTRINSICS).found
    # the same 2 px line is a tape when 2 px are expected (the search is not what rejects it)
    assert LineDetector(DetectorConfig(tape_width_px=2.0)).process(seam, PAPER_INTRINSICS).found


def test_the_learned_width_is_kept_while_tracking_and_forgotten_after_reset() -> None:
    det = LineDetector(DetectorConfig(camera_height=TOO_HIGH, forward_direction=0.3))
    frames = [render(*pose_for_features(0.1 + 0.01 * i, 0.3 + 0.01 * i), "default")
              for i in range(4)]
    first = det.process(frames[0], PAPER_INTRINSICS, stamp=0.0)
    # dark and light at 3.2 px, then dark again at the measured width
    assert first.found and first.hypotheses == 3
    tracked = det.process(frames[1], PAPER_INTRINSICS, stamp=0.1)
    assert tracked.found and tracked.hypotheses == 1      # straight at the learned width
    det.reset()
    again = det.process(frames[2], PAPER_INTRINSICS, stamp=0.2)
    assert again.found and again.hypotheses == 3          # searched again from the expected width
    # a continuity timeout forgets it too
    lost = det.process(frames[3], PAPER_INTRINSICS, stamp=0.2 + 5.0)
    assert lost.found and lost.hypotheses == 3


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
    # the right height, or a width in pixels: no hint
    right = LineDetector(DetectorConfig(forward_direction=0.3))
    assert right.process(frames[0], PAPER_INTRINSICS, stamp=0.0).found
    assert right.camera_height_hint() is None
    pixels = LineDetector(DetectorConfig(tape_width_px=20.0, forward_direction=0.3))
    assert pixels.process(frames[0], PAPER_INTRINSICS, stamp=0.0).found
    assert pixels.camera_height_hint() is None


def test_a_narrow_tape_in_a_big_image_reads_the_same_at_the_coarser_level() -> None:
    # 0.035 m tape, 1 m below the paper camera: 5.6 px in 640x480; the automatic level processes
    # it at half resolution (2.8 px), where it must read as precisely as at full resolution
    for pose in _poses():
        theta = true_features(*pose)[1]
        img = render(*pose, "moderate", tape_width=0.035)
        results = []
        for downsample in (-1, 0):
            det = LineDetector(DetectorConfig(tape_width_m=0.035, camera_height=1.0,
                                              downsample=downsample, forward_direction=theta))
            result = det.process(img, PAPER_INTRINSICS)
            assert result.found and result.confidence >= 0.9, (pose, downsample, result.reason)
            rho_px, theta_deg = _errors(result, pose)
            assert rho_px < 0.3 and theta_deg < 0.1, (pose, downsample, rho_px, theta_deg)
            results.append(result)
        auto, full = results
        assert abs(auto.rho - full.rho) * PX_PER_UNIT < 0.2
        assert math.degrees(angle_error(auto.theta, full.theta)) < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("rung, indices", [
    (1.0, (39, 99, 154, 177, 181)),
    (detector._WIDE_RUNG, (75, 99, 181, 236, 282)),
])
def test_a_line_the_width_search_rejects_leaves_no_tracking_behind(
        monkeypatch, rung, indices) -> None:
    # frames of the floors benchmark where, with paper.yaml's 1 m camera height, the second
    # pass (during the first or after it) finds a line that the width search then rejects (not
    # confirmed, or not convincing); without the wide rung, then with it (39, 154 and 177 are
    # found there)
    monkeypatch.setattr(detector, "_WIDE_RUNG", rung)
    gen = FloorFrames(7)
    rejected = [gen.frame(i) for i in indices]
    later = rejected + [gen.frame(i) for i in (1, 2, 3)]
    for frame in rejected:
        intr = CameraIntrinsics.from_camera_info(frame.width, frame.height, frame.k, frame.d)
        det = LineDetector(DetectorConfig(camera_height=1.0))
        first = det.process_image(frame.image.tobytes(), frame.width, frame.height, frame.step,
                                  frame.encoding, intr, stamp=0.0)
        assert not first.found, frame.index
        for nxt in later:
            intr2 = CameraIntrinsics.from_camera_info(nxt.width, nxt.height, nxt.k, nxt.d)
            after = det.process_image(nxt.image.tobytes(), nxt.width, nxt.height, nxt.step,
                                      nxt.encoding, intr2, stamp=0.1)
            fresh = LineDetector(DetectorConfig(camera_height=1.0)).process_image(
                nxt.image.tobytes(), nxt.width, nxt.height, nxt.step, nxt.encoding, intr2,
                stamp=0.1)
            assert (after.found, after.rho, after.theta) == (fresh.found, fresh.rho,
                                                             fresh.theta), (frame.index,
                                                                            nxt.index)
            det.reset()
            det.process_image(frame.image.tobytes(), frame.width, frame.height, frame.step,
                              frame.encoding, intr, stamp=0.0)
