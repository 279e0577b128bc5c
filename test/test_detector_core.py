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
Line detection core on frames from the simulator's renderer.

Accuracy, no line, two lines, crossing lines, border, occlusion, polarity, ROI, distortion, the
direction-of-travel ambiguity and continuity, confidence, image decoding and configuration
checks.
"""
from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from _detector_helpers import (PAPER_INTRINSICS, PAPER_LINE, PX_PER_UNIT, angle_error,
                               pose_for_features,
                               pose_with_features, render, true_features)
from visionpf_ros.core.geometry.camera import (CameraIntrinsics, GroundLine, line_features,
                                               wrap_angle)
from visionpf_ros.core.line_detection import (DetectorConfig, FloorMount, ImageFormatError,
                                              LineDetector, draw_detection, image_to_gray)


def finding(reason: str):
    """Mark a check the floor pipeline fails today (issue 28): it must start to pass."""
    return pytest.mark.xfail(strict=True, reason=f"floor pipeline finding (issue 28): {reason}")


def detect_pose(x: float, y: float, yaw: float, condition: str = "default",
                detector: LineDetector | None = None,
                **render_kwargs):
    """Detect with a fresh detector whose forward direction is the true theta (no ambiguity)."""
    _, theta = true_features(x, y, yaw)
    det = detector or LineDetector(DetectorConfig(forward_direction=theta))
    return det.process(render(x, y, yaw, condition, **render_kwargs), PAPER_INTRINSICS)


def errors(result, x: float, y: float, yaw: float) -> tuple[float, float]:
    """(|rho error| [px], |theta error| [deg])."""
    rho, theta = true_features(x, y, yaw)
    return abs(result.rho - rho) * PX_PER_UNIT, math.degrees(angle_error(result.theta, theta))


# ---------------------------------------------------------------------------------- accuracy
@pytest.mark.parametrize("condition, max_rho_px, max_theta_deg", [
    ("clean", 0.1, 0.02), ("moderate", 0.5, 0.1), ("blur", 0.5, 0.1),
    pytest.param("lighting", 0.5, 0.1, marks=finding("a tape under a strong brightness "
                                                     "gradient scores 0.26: no line")),
    ("tiles", 0.5, 0.1),
])
def test_median_accuracy_on_rendered_frames(condition: str, max_rho_px: float,
                                            max_theta_deg: float) -> None:
    rng = np.random.default_rng(7)
    errs = []
    for _ in range(12):
        pose = pose_with_features(rng)
        result = detect_pose(*pose, condition)
        assert result.found, (condition, pose, result.reason)
        assert 0.0 <= result.confidence <= 1.0
        errs.append(errors(result, *pose))
    med = np.median(np.array(errs), axis=0)
    assert med[0] <= max_rho_px and med[1] <= max_theta_deg, (condition, med)


def test_strong_noise_has_no_gross_failure() -> None:
    rng = np.random.default_rng(11)
    for _ in range(10):
        pose = pose_with_features(rng)
        result = detect_pose(*pose, "strong")
        assert result.found, result.reason
        rho_px, theta_deg = errors(result, *pose)
        assert theta_deg < 2.0 and rho_px < 4.0, (pose, rho_px, theta_deg)


def test_colour_frames_give_the_same_line_as_mono() -> None:
    pose = pose_for_features(0.2, 0.7)
    mono = detect_pose(*pose, "moderate")
    bgr = render(*pose, "moderate", encoding="bgr8")
    gray = image_to_gray(bgr.tobytes(), 640, 480, 640 * 3, "bgr8")
    colour = LineDetector(DetectorConfig(forward_direction=0.7)).process(gray, PAPER_INTRINSICS)
    assert colour.found and mono.found
    assert abs(colour.rho - mono.rho) * PX_PER_UNIT < 0.3
    assert math.degrees(abs(colour.theta - mono.theta)) < 0.1


def test_coloured_tape_stands_out_in_its_channel() -> None:
    # Orange tape on a grey floor: luma 153 vs 170 (too faint), blue channel 40 vs 170.
    pose = pose_for_features(0.4, -0.6)
    look = dict(tape_color_rgb=(220.0, 140.0, 40.0), floor_color_rgb=(170.0, 170.0, 170.0))
    frame = render(*pose, "default", encoding="rgb8", **look)
    det = LineDetector(DetectorConfig(forward_direction=-0.6))
    blue = det.process(image_to_gray(frame.tobytes(), 640, 480, 1920, "rgb8", channel="blue"),
                       PAPER_INTRINSICS)
    assert blue.found
    rho_px, theta_deg = errors(blue, *pose)
    assert rho_px < 0.5 and theta_deg < 0.1
    luma = det.process(image_to_gray(frame.tobytes(), 640, 480, 1920, "rgb8"), PAPER_INTRINSICS)
    assert not luma.found or luma.confidence < blue.confidence
    bgr = frame[..., ::-1].copy()
    assert np.array_equal(image_to_gray(bgr.tobytes(), 640, 480, 1920, "bgr8", channel="blue"),
                          frame[..., 2])
    with pytest.raises(ValueError, match="channel"):
        image_to_gray(frame.tobytes(), 640, 480, 1920, "rgb8", channel="hue")


@pytest.mark.slow
@finding("no ridge found among blotches as dark as the tape")
def test_the_tape_is_found_on_a_heavily_textured_floor_and_the_floor_alone_is_no_line() -> None:
    # blotches as dark as the tape (the legacy detector needed line_filter for these)
    rng = np.random.default_rng(21)
    for _ in range(4):
        pose = pose_with_features(rng)
        result = detect_pose(*pose, "default", floor_contrast=70.0)
        assert result.found, result.reason
        rho_px, theta_deg = errors(result, *pose)
        assert rho_px < 0.5 and theta_deg < 0.1
    far = GroundLine(0.0, 50.0, 0.0)
    blank = render(0.0, 0.0, 0.0, "default", lines=(far,), floor_contrast=70.0)
    assert not LineDetector().process(blank, PAPER_INTRINSICS).found


# ---------------------------------------------------------------------------------- no line
def test_floor_without_tape_is_no_line() -> None:
    far = GroundLine(0.0, 50.0, 0.0)  # 50 m away: out of view
    for condition in ("default", "moderate", "tiles", "strong"):
        det = LineDetector()
        result = det.process(render(0.0, 0.0, 0.3, condition, lines=(far,)), PAPER_INTRINSICS)
        assert not result.found, (condition, result)
        assert math.isnan(result.rho) and math.isnan(result.theta) and result.confidence == 0.0
        assert result.reason


def test_uniform_and_pure_noise_images_are_no_line() -> None:
    det = LineDetector()
    for img in (np.full((480, 640), 128, np.uint8), np.zeros((480, 640), np.uint8),
                np.random.default_rng(0).integers(0, 256, (480, 640), dtype=np.uint8)):
        assert not det.process(img, PAPER_INTRINSICS).found


def test_short_dash_is_rejected_by_min_length() -> None:
    img = np.full((480, 640), 170, np.uint8)
    cv2.line(img, (300, 240), (320, 240), 40, 8)  # a 20 px dark blob
    assert not LineDetector().process(img, PAPER_INTRINSICS).found


# ---------------------------------------------------------------------------------- several lines
def test_two_lines_first_frame_takes_the_dominant_one() -> None:
    # The paper's line through the centre (long chord) and a second one clipping a corner.
    pose = pose_for_features(0.0, 0.3)
    second = GroundLine(pose[0] + 1.7, pose[1] + 1.2, 2.0)
    result = detect_pose(*pose, "moderate", lines=(PAPER_LINE, second))
    assert result.found
    rho_px, theta_deg = errors(result, *pose)
    assert rho_px < 0.5 and theta_deg < 0.1


def test_two_lines_tracking_keeps_the_line_continuous_with_the_previous_frame() -> None:
    pose = pose_for_features(0.0, 0.3)
    other = GroundLine(pose[0] + 1.2, pose[1] + 0.9, 2.0)  # shorter chord: not the dominant one
    rho_o, theta_o = line_features(*pose, other)
    det = LineDetector(DetectorConfig(forward_direction=theta_o))
    alone = det.process(render(*pose, "moderate", lines=(other,)), PAPER_INTRINSICS, stamp=0.0)
    assert alone.found and angle_error(alone.theta, theta_o) < 0.01
    both = det.process(render(*pose, "moderate", lines=(PAPER_LINE, other)), PAPER_INTRINSICS,
                       stamp=0.1)
    assert both.found
    assert angle_error(both.theta, theta_o) < math.radians(0.2)
    assert abs(both.rho - rho_o) * PX_PER_UNIT < 1.0
    # A fresh detector prefers the dominant (paper) line on the same frame.
    fresh = LineDetector(DetectorConfig(forward_direction=0.3)).process(
        render(*pose, "moderate", lines=(PAPER_LINE, other)), PAPER_INTRINSICS)
    assert angle_error(fresh.theta, 0.3) < math.radians(0.1)


def test_crossing_lines_give_one_of_them_accurately() -> None:
    pose = pose_for_features(0.05, 0.2)
    # crosses the paper line in view
    cross = GroundLine(pose[0], pose[1], PAPER_LINE.heading + 1.2)
    result = LineDetector(DetectorConfig(forward_direction=0.2)).process(
        render(*pose, "moderate", lines=(PAPER_LINE, cross)), PAPER_INTRINSICS)
    assert result.found
    truths = [line_features(*pose, PAPER_LINE), line_features(*pose, cross)]
    theta_err = min(min(angle_error(result.theta, t),
                        angle_error(result.theta + math.pi, t)) for _, t in truths)
    assert math.degrees(theta_err) < 0.3


# ---------------------------------------------------------------------------------- border,
# occlusion
@finding("a tape half outside the image scores 0.02: no line")
def test_line_touching_the_image_border() -> None:
    # theta = 0: a vertical image line; rho = 1.95 puts its centre 7.5 px from the left edge.
    pose = pose_for_features(1.95, 0.0)
    result = detect_pose(*pose, "default")
    assert result.found, result.reason
    rho_px, theta_deg = errors(result, *pose)
    assert theta_deg < 0.2 and rho_px < 1.0
    # Centre on the edge, slightly slanted: half the tape (more at one end) is outside. Still
    # found; the visible part's centre is off by up to the lost half width (4 px), which also tilts
    # it.
    pose = pose_for_features(1.997, 0.02)
    result = detect_pose(*pose, "default")
    assert result.found, result.reason
    rho_px, theta_deg = errors(result, *pose)
    assert theta_deg < 1.0 and rho_px < 4.0


def test_line_clipping_a_corner() -> None:
    pose = pose_for_features(1.9, 0.9)  # short chord near the top-left corner
    result = detect_pose(*pose, "default")
    assert result.found, result.reason
    rho_px, theta_deg = errors(result, *pose)
    assert theta_deg < 1.0 and rho_px < 1.0


def test_partial_occlusion_keeps_the_line() -> None:
    pose = pose_for_features(0.0, 0.0)  # vertical line through the image centre (u = 319.5)
    occluders = [(320, 120, 45), (320, 300, 60)]
    result = detect_pose(*pose, "moderate", occluders=occluders)
    assert result.found
    rho_px, theta_deg = errors(result, *pose)
    assert rho_px < 0.5 and theta_deg < 0.1
    clear = detect_pose(*pose, "moderate")
    assert result.confidence < clear.confidence  # less of the chord is covered


# ---------------------------------------------------------------------------------- options
@pytest.mark.slow
def test_light_tape_on_dark_floor_needs_light_polarity() -> None:
    pose = pose_for_features(-0.4, -0.5)
    look = dict(tape_intensity=220.0, floor_intensity=60.0, floor_contrast=10.0, noise_sigma=5.0)
    img = render(*pose, "default", **look)
    light = LineDetector(DetectorConfig(polarity="light", forward_direction=-0.5))
    light = light.process(img, PAPER_INTRINSICS)
    assert light.found
    rho_px, theta_deg = errors(light, *pose)
    assert rho_px < 0.5 and theta_deg < 0.1


@finding("polarity dark reports the light tape on a dark floor (confidence 0.99)")
def test_a_light_tape_is_no_line_for_dark_polarity() -> None:
    pose = pose_for_features(-0.4, -0.5)
    look = dict(tape_intensity=220.0, floor_intensity=60.0, floor_contrast=10.0, noise_sigma=5.0)
    img = render(*pose, "default", **look)
    assert not LineDetector(DetectorConfig(polarity="dark")).process(img, PAPER_INTRINSICS).found


def test_region_of_interest_excludes_a_line_outside_it() -> None:
    pose = pose_for_features(0.0, 0.0)  # vertical line at u = 319.5
    img = render(*pose, "default")
    outside = LineDetector(DetectorConfig(roi=(400, 0, 0, 0)))
    assert not outside.process(img, PAPER_INTRINSICS).found
    inside = LineDetector(DetectorConfig(roi=(200, 100, 240, 300))).process(img, PAPER_INTRINSICS)
    assert inside.found
    rho_px, theta_deg = errors(inside, *pose)
    assert rho_px < 0.5 and theta_deg < 0.2


@pytest.mark.parametrize("scale", [0.5, 2.0])
def test_other_image_resolutions_give_the_same_line(scale: float) -> None:
    # the same camera at half and twice the resolution: the tape 4 and 16 px wide
    intr = CameraIntrinsics(int(640 * scale), int(480 * scale), 160.0 * scale, 160.0 * scale,
                            (640 * scale - 1) / 2, (480 * scale - 1) / 2)
    pose = pose_for_features(0.5, -1.0)
    det = LineDetector(DetectorConfig(forward_direction=-1.0))
    result = det.process(render(*pose, "moderate", intrinsics=intr), intr)
    assert result.found, result.reason
    rho_px, theta_deg = errors(result, *pose)
    assert rho_px < 0.5 and theta_deg < 0.1


def test_distorted_camera_is_undistorted_before_fitting() -> None:
    intr = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5, (-0.02, 0.001, 0.0, 0.0, 0.0))
    pose = pose_for_features(0.8, 0.4)
    img = render(*pose, "default", intrinsics=intr)
    result = LineDetector(DetectorConfig(forward_direction=0.4)).process(img, intr)
    assert result.found
    rho_px, theta_deg = errors(result, *pose)
    assert rho_px < 0.5 and theta_deg < 0.2
    # Ignoring the distortion fits a chord of the curved image line instead.
    naive = LineDetector(DetectorConfig(forward_direction=0.4)).process(img, PAPER_INTRINSICS)
    assert errors(naive, *pose)[0] > 3 * rho_px


# ---------------------------------------------------------------------------------- ambiguity
@pytest.mark.parametrize("theta", [0.3, -1.2, 1.5, 2.5, -2.9])
def test_first_frame_direction_is_within_90_deg_of_forward(theta: float) -> None:
    pose = pose_for_features(0.3, theta)
    result = LineDetector().process(render(*pose, "default"), PAPER_INTRINSICS)
    assert result.found and abs(result.theta) <= math.pi / 2
    rho_true, theta_true = true_features(*pose)
    if abs(theta_true) > math.pi / 2:  # the detector reports the opposite direction of travel
        rho_true, theta_true = -rho_true, wrap_angle(theta_true + math.pi)
    assert angle_error(result.theta, theta_true) < math.radians(0.1)
    assert abs(result.rho - rho_true) * PX_PER_UNIT < 0.5


def test_forward_direction_parameter_selects_the_opposite_travel() -> None:
    pose = pose_for_features(0.3, 0.4)
    det = LineDetector(DetectorConfig(forward_direction=math.pi))
    result = det.process(render(*pose), PAPER_INTRINSICS)
    assert angle_error(result.theta, 0.4 + math.pi) < math.radians(0.1)
    assert abs(result.rho + 0.3) * PX_PER_UNIT < 0.5


def rotating_sequence(detector: LineDetector, thetas, rho: float = 0.2,
                      condition: str = "default", seed: int | None = None):
    out = []
    for k, theta in enumerate(thetas):
        look = {} if seed is None else dict(seed=seed + k)  # a floor and noise of its own
        result = detector.process(render(*pose_for_features(rho, theta), condition, **look),
                                  PAPER_INTRINSICS, stamp=0.1 * k)
        assert result.found
        out.append(result)
    return out


def test_theta_stays_continuous_past_90_and_180_degrees() -> None:
    thetas = np.linspace(0.0, 1.3 * math.pi, 14)  # ~0.29 rad per frame, through +90 and +180 deg
    wrapped = rotating_sequence(LineDetector(), thetas, seed=0)
    for result, theta in zip(wrapped, thetas):
        assert angle_error(result.theta, theta) < math.radians(0.2)  # never flipped by pi
        assert -math.pi <= result.theta < math.pi
        assert abs(result.rho - 0.2) * PX_PER_UNIT < 0.5
    unwrapped = rotating_sequence(LineDetector(DetectorConfig(unwrap_theta=True)), thetas, seed=0)
    assert np.allclose([r.theta for r in unwrapped], thetas, atol=math.radians(0.2))


def test_continuity_timeout_and_backwards_stamp_reinitialise_the_direction() -> None:
    det = LineDetector(DetectorConfig(continuity_timeout=0.5))
    rotating_sequence(det, np.linspace(0.0, 2.4, 9))  # now tracking theta ~ 2.4 (beyond 90 deg)
    frame = render(*pose_for_features(0.2, 2.4))
    assert angle_error(det.process(frame, PAPER_INTRINSICS, stamp=0.9).theta, 2.4) < 0.01
    # Long gap: back to the first-frame rule (within 90 deg of forward).
    assert angle_error(det.process(frame, PAPER_INTRINSICS, stamp=5.0).theta, 2.4 - math.pi) < 0.01
    # stamps 0, 0.1, 0.2: backwards, the direction restarts from forward_direction (the
    # first frame 2.4 - pi, not 2.4), then follows the sequence
    rotating_sequence(det, np.linspace(2.4 - math.pi, 2.4 - math.pi + 0.4, 3))
    theta = det.process(frame, PAPER_INTRINSICS, stamp=0.3).theta
    assert theta == pytest.approx(2.4 - math.pi, abs=0.01)
    # a direction more than max_jump_theta from the tracked one is no line until the timeout
    jumped = det.process(render(*pose_for_features(0.2, 2.4 - math.pi + 0.6)), PAPER_INTRINSICS,
                         stamp=0.4)
    assert not jumped.found and "max_jump_theta" in jumped.reason


def test_new_parameters_and_a_recalibrated_camera_keep_the_direction_a_new_mount_not() -> None:
    det = LineDetector(DetectorConfig(continuity_timeout=10.0))
    rotating_sequence(det, np.linspace(0.0, 2.4, 9))  # now tracking theta ~ 2.4 (beyond 90 deg)
    frame = render(*pose_for_features(0.2, 2.4))
    assert angle_error(det.process(frame, PAPER_INTRINSICS, stamp=0.9).theta, 2.4) < 0.01
    det.config = replace(det.config, min_confidence=0.4)
    assert angle_error(det.process(frame, PAPER_INTRINSICS, stamp=1.0).theta, 2.4) < 0.01
    # The same frame from a recalibrated camera: a new floor view, the same direction of travel
    # (the tape found anew in it; the direction never jumps, docs/line_detector.md).
    other = replace(PAPER_INTRINSICS, fx=PAPER_INTRINSICS.fx * 1.001)
    assert angle_error(det.process(frame, other, stamp=1.1).theta, 2.4) < 0.01
    # A new believed mount restarts the tracking: the first-frame rule.
    det.mount = FloorMount(window=0.5)
    assert angle_error(det.process(frame, other, stamp=1.2).theta, 2.4 - math.pi) < 0.01


def test_no_line_frames_within_the_timeout_keep_the_direction() -> None:
    det = LineDetector(DetectorConfig(continuity_timeout=1.0))
    rotating_sequence(det, np.linspace(1.2, 2.0, 4))
    blank = np.full((480, 640), 170, np.uint8)
    assert not det.process(blank, PAPER_INTRINSICS, stamp=0.4).found
    result = det.process(render(*pose_for_features(0.2, 2.1)), PAPER_INTRINSICS, stamp=0.5)
    assert angle_error(result.theta, 2.1) < 0.01


# ---------------------------------------------------------------------------------- confidence
def test_a_clear_tape_has_a_confidence_above_0_9() -> None:
    # the reported line's calibration (round 7): clear downward lines are right 99 % of the time
    assert detect_pose(*pose_for_features(0.1, 0.5), "default").confidence > 0.9


@pytest.mark.slow
def test_confidence_drops_with_low_contrast_and_threshold_rejects() -> None:
    pose = pose_for_features(0.1, 0.5)
    strong = detect_pose(*pose, "default")
    faint_look = dict(tape_intensity=160.0, floor_intensity=170.0, floor_contrast=5.0,
                      noise_sigma=6.0)
    faint = detect_pose(*pose, "default", **faint_look)
    assert strong.found and faint.confidence < strong.confidence
    strict = LineDetector(DetectorConfig(min_confidence=1.0, forward_direction=0.5))
    occluded = strict.process(render(*pose, "default", occluders=[(320, 240, 120)]),
                              PAPER_INTRINSICS)
    assert not occluded.found and "confidence" in occluded.reason


def test_debug_drawing_marks_the_line() -> None:
    pose = pose_for_features(0.0, 0.0)
    img = render(*pose, "clean")
    result = LineDetector().process(img, PAPER_INTRINSICS)
    canvas = draw_detection(img, result, (0, 0, 640, 480))
    assert canvas.shape == (480, 640, 3)
    red = (canvas[..., 2] > 200) & (canvas[..., 1] < 50)
    assert red[:, 310:330].sum() > 300 and red[:, :300].sum() < 50
    none = draw_detection(img,
                          LineDetector().process(np.full((480, 640), 170, np.uint8),
                                                 PAPER_INTRINSICS))
    assert none.shape == (480, 640, 3)


# ---------------------------------------------------------------------------------- decoding
def test_image_to_gray_encodings_and_step() -> None:
    rng = np.random.default_rng(3)
    bgr = rng.integers(0, 256, (6, 5, 3), dtype=np.uint8)
    ref = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    padded = np.zeros((6, 20), np.uint8)
    padded[:, :15] = bgr.reshape(6, 15)
    assert np.array_equal(image_to_gray(padded.tobytes(), 5, 6, 20, "bgr8"), ref)
    rgb = bgr[..., ::-1].copy()
    assert np.array_equal(image_to_gray(rgb.tobytes(), 5, 6, 15, "rgb8"), ref)
    mono = np.zeros((6, 8), np.uint8)
    mono[:, :5] = ref
    assert np.array_equal(image_to_gray(mono.tobytes(), 5, 6, 8, "mono8"), ref)
    rgba = cv2.cvtColor(rgb, cv2.COLOR_RGB2RGBA)
    assert np.array_equal(image_to_gray(rgba.tobytes(), 5, 6, 20, "rgba8"), ref)
    img16 = ref.astype(np.uint16) * 16  # 12-bit data in 16-bit words
    for big in (False, True):
        data = img16.astype(">u2" if big else "<u2").tobytes()
        out = image_to_gray(data, 5, 6, 10, "mono16", is_bigendian=big)
        assert np.abs(out.astype(int) - ref.astype(int) * 255 / ref.max()).max() <= 1
    bayer = np.full((6, 6), 100, np.uint8)
    assert image_to_gray(bayer.tobytes(), 6, 6, 6, "bayer_rggb8").shape == (6, 6)


@pytest.mark.parametrize("args, match", [
    ((b"", 0, 0, 0, "mono8"), "zero-sized"),
    ((b"\0" * 12, 4, 3, 4, "yuv422"), "unsupported encoding"),
    ((b"\0" * 11, 4, 3, 4, "mono8"), "data length"),
    ((b"\0" * 13, 4, 3, 4, "mono8"), "data length"),
    ((b"\0" * 12, 4, 3, 4, "bgr8"), "step"),
    ((b"\0" * 27, 4, 3, 9, "mono16"), "odd step"),
])
def test_image_to_gray_rejects_bad_buffers(args, match: str) -> None:
    with pytest.raises(ImageFormatError, match=match):
        image_to_gray(*args)


def test_detector_rejects_mismatched_frames() -> None:
    det = LineDetector()
    with pytest.raises(ValueError, match="does not match"):
        det.process(np.zeros((240, 320), np.uint8), PAPER_INTRINSICS)
    with pytest.raises(ValueError, match="8-bit"):
        det.process(np.zeros((480, 640), np.float32), PAPER_INTRINSICS)


@pytest.mark.parametrize("kwargs", [
    dict(polarity="grey"), dict(tape_width_px=-1.0), dict(tape_width_px=0.5),
    dict(tape_width_m=0.0), dict(camera_height=0.0), dict(color_channel="hue"),
    dict(min_confidence=1.5), dict(min_length_px=math.nan), dict(min_length_px=1.0),
    dict(roi=(0, 0, -1, 0)), dict(roi=(0, 0, 1)), dict(max_jump_theta=0.0),
    dict(continuity_timeout=-1.0), dict(forward_direction=4.0),
])
def test_config_validation(kwargs) -> None:
    # every rejection names its field
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        DetectorConfig(**kwargs)


def test_empty_roi_is_no_line() -> None:
    det = LineDetector(DetectorConfig(roi=(700, 0, 0, 0)))
    result = det.process(render(0.0, 0.0, 0.0), PAPER_INTRINSICS)
    assert not result.found and "region of interest" in result.reason
