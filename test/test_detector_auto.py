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
Detector defaults that work without per-floor settings, on the floor pipeline.

Automatic polarity and colour channel (stable while tracking), the tape width as a prior, no
false line on textured floors without tape, the rejectors of floor structure (parallel twins,
grids, seams; each one's flag turns it off), short tapes, the per-camera work done at
CameraInfo time, and frames read the same whatever came before.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from _detector_helpers import (PAPER_INTRINSICS, PX_PER_UNIT, angle_error, pose_for_features,
                               pose_with_features, render, true_features)
from sim_node import floors
from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.line_detection import DetectorConfig, LineDetector
from visionpf_ros.core.vision import floor_view
from visionpf_ros.core.vision.tape import TUNING, TapePrior, find_tape

LIGHT_ON_DARK = dict(tape_intensity=225.0, floor_intensity=70.0, floor_contrast=12.0)
# orange tape on a grey floor of the same luma (0.299 R + 0.587 G + 0.114 B = 152.6)
ORANGE_ON_GREY = dict(tape_color_rgb=(220.0, 140.0, 40.0), floor_color_rgb=(153.0, 153.0, 153.0),
                      floor_contrast=8.0)


def finding(reason: str):
    """Mark a check the floor pipeline fails today (issue 28): it must start to pass."""
    return pytest.mark.xfail(strict=True, reason=f"floor pipeline finding (issue 28): {reason}")


def errors_px_deg(result, pose) -> tuple[float, float]:
    rho, theta = true_features(*pose)
    return abs(result.rho - rho) * PX_PER_UNIT, math.degrees(angle_error(result.theta, theta))


def without(image: np.ndarray, **flags) -> bool:
    """Tell whether the paper camera's view of ``image`` holds a tape with rejectors off."""
    det = LineDetector()
    det.prepare(PAPER_INTRINSICS)
    tape, _, _ = find_tape(det.plan.view(image), TapePrior(0.05), None,
                           dataclasses.replace(TUNING, **flags))
    return tape is not None and tape.confidence >= TUNING.accept


@pytest.mark.slow
def test_auto_polarity_reads_light_tape_on_a_dark_floor() -> None:
    rng = np.random.default_rng(5)
    for _ in range(5):
        pose = pose_with_features(rng, max_rho=0.8)
        det = LineDetector(DetectorConfig(forward_direction=true_features(*pose)[1]))
        result = det.process(render(*pose, "default", **LIGHT_ON_DARK), PAPER_INTRINSICS)
        assert result.found and result.polarity == "light", result.reason
        rho_px, theta_deg = errors_px_deg(result, pose)
        assert rho_px < 0.3 and theta_deg < 0.05
        det.reset()
        dark = det.process(render(*pose, "default"), PAPER_INTRINSICS)
        assert dark.found and dark.polarity == "dark"


@finding("polarity dark reports a light tape on a dark floor")
def test_the_manual_polarity_still_applies() -> None:
    pose = pose_for_features(0.2, 0.4)
    forced = LineDetector(DetectorConfig(polarity="dark", forward_direction=0.4))
    assert not forced.process(render(*pose, "default", **LIGHT_ON_DARK), PAPER_INTRINSICS).found


def test_auto_polarity_is_kept_while_tracking() -> None:
    det = LineDetector(DetectorConfig(forward_direction=0.3))
    results = [det.process(render(*pose_for_features(0.3 + 0.02 * i, 0.3 + 0.03 * i), "default",
                                  **LIGHT_ON_DARK), PAPER_INTRINSICS, stamp=0.1 * i)
               for i in range(6)]
    assert all(r.found and r.polarity == "light" for r in results)
    for i, r in enumerate(results):
        rho_px, theta_deg = errors_px_deg(r, pose_for_features(0.3 + 0.02 * i, 0.3 + 0.03 * i))
        assert rho_px < 0.5 and theta_deg < 0.1, (i, rho_px, theta_deg)
    det.reset()
    assert det.process(render(*pose_for_features(0.3, 0.3), "default"),
                       PAPER_INTRINSICS).polarity == "dark"


@finding("a faint tape (contrast 19, noise 8) scores 0.02: no line")
def test_a_faint_tape_is_found_and_tracked() -> None:
    faint = dict(tape_intensity=151.0, floor_intensity=170.0, floor_contrast=8.0,
                 noise_sigma=8.0)
    pose = pose_for_features(0.1, 0.5)
    det = LineDetector(DetectorConfig(forward_direction=0.5))
    new = det.process(render(*pose, "default", **faint), PAPER_INTRINSICS, stamp=0.0)
    assert new.found and new.confidence > 0.5, new.reason
    moved = pose_for_features(0.12, 0.52)
    tracked = det.process(render(*moved, "default", **faint), PAPER_INTRINSICS, stamp=0.1)
    assert tracked.found
    rho_px, theta_deg = errors_px_deg(tracked, moved)
    assert rho_px < 0.5 and theta_deg < 0.1


def test_auto_colour_channel_finds_a_tape_of_the_floor_luma() -> None:
    pose = pose_for_features(0.4, -0.6)
    frame = render(*pose, "default", encoding="rgb8", **ORANGE_ON_GREY)
    for order, img in (("rgb", frame), ("bgr", np.ascontiguousarray(frame[..., ::-1]))):
        det = LineDetector(DetectorConfig(forward_direction=-0.6))
        result = det.process(img, PAPER_INTRINSICS, channel_order=order)
        assert result.found and result.channel != "gray", result.reason
        rho_px, theta_deg = errors_px_deg(result, pose)
        assert rho_px < 0.5 and theta_deg < 0.1
    # the same through the buffer interface the node uses
    det = LineDetector(DetectorConfig(forward_direction=-0.6))
    result = det.process_image(frame.tobytes(), 640, 480, 640 * 3, "rgb8", PAPER_INTRINSICS)
    assert result.found and errors_px_deg(result, pose)[0] < 0.5


@pytest.mark.parametrize("told", [0.05, 0.1, 0.2])
def test_the_tape_width_is_measured_and_telling_it_never_makes_it_worse(told: float) -> None:
    # a 0.1 m tape seen from 1 m is 16 px: found and measured whatever width is told
    with pytest.raises(ValueError, match="tape_width_m"):
        DetectorConfig(tape_width_m=-0.05)
    pose = pose_for_features(0.25, 0.5)
    img = render(*pose, "default", tape_width=0.1)
    result = LineDetector(DetectorConfig(tape_width_m=told, forward_direction=0.5)).process(
        img, PAPER_INTRINSICS)
    assert result.found and abs(result.width_px - 16.0) < 3.0, (told, result.reason)
    rho_px, theta_deg = errors_px_deg(result, pose)
    assert rho_px < 0.5 and theta_deg < 0.1   # 0.3 px, 0.05 deg: below


def test_a_wide_tape_is_read_within_0_3_px_and_0_05_deg() -> None:
    pose = pose_for_features(0.25, 0.5)
    result = LineDetector(DetectorConfig(tape_width_m=0.1, forward_direction=0.5)).process(
        render(*pose, "default", tape_width=0.1), PAPER_INTRINSICS)
    rho_px, theta_deg = errors_px_deg(result, pose)
    assert rho_px < 0.3 and theta_deg < 0.05


@finding("color_channel gray reports the orange tape of the floor's luma (confidence 0.96)")
def test_the_manual_colour_channel_still_applies() -> None:
    frame = render(*pose_for_features(0.4, -0.6), "default", encoding="rgb8", **ORANGE_ON_GREY)
    luma_only = LineDetector(DetectorConfig(color_channel="gray", forward_direction=-0.6))
    assert not luma_only.process(frame, PAPER_INTRINSICS, channel_order="rgb").found


def _no_tape_frames(count: int):
    gen = floors.FloorFrames(floors.DEV_SEED)
    frames, index = [], 0
    while len(frames) < count:
        if np.random.default_rng((floors.DEV_SEED, index)).uniform() < gen.no_tape_fraction:
            frames.append(gen.frame(index))
        index += 1
    return frames


@pytest.mark.slow
@finding("frame 96 of the dev seed (concrete, 1280x720, no tape) is a line with 0.77")
def test_no_false_line_on_textured_floors_without_tape() -> None:
    frames = _no_tape_frames(12)
    assert len({f.info["floor"] for f in frames}) >= 4
    false = []
    for f in frames:
        intr = CameraIntrinsics.from_camera_info(f.width, f.height, f.k, f.d)
        det = LineDetector(DetectorConfig(camera_height=f.camera_height))
        det.prepare(intr)
        result = det.process_image(f.image.tobytes(), f.width, f.height, f.step, f.encoding, intr)
        if result.found:
            false.append((f.index, f.groups, result.confidence))
    assert not false


def _bands(offsets_px: tuple[float, ...], rng: np.random.Generator) -> np.ndarray:
    """640x480 grey floor with dark 8 px bands (the paper camera's tape) at 20 deg."""
    img = rng.normal(170.0, 3.0, (480, 640))
    v, u = np.mgrid[0:480, 0:640]
    across = (u - 319.5) * math.cos(math.radians(20.0)) + (v - 239.5) * math.sin(
        math.radians(20.0))
    for off in offsets_px:
        img = np.where(np.abs(across - off) <= 4.0, 60.0 + rng.normal(0.0, 3.0, img.shape), img)
    return np.clip(img, 0, 255).astype(np.uint8)


def test_a_family_of_parallel_lines_is_floor_structure_not_tape() -> None:
    rng = np.random.default_rng(3)
    single = _bands((0.0,), rng)
    grout = _bands((-160.0, 0.0, 160.0), rng)     # tile grout of the tape's width
    pair = _bands((0.0, 120.0), rng)
    assert LineDetector(DetectorConfig()).process(single, PAPER_INTRINSICS).found
    for img in (grout, pair):
        result = LineDetector(DetectorConfig()).process(img, PAPER_INTRINSICS)
        assert not result.found, result
    # a twin narrower or fainter than the line is no twin: seams beside a tape
    faint = np.minimum(single, _bands((120.0,), rng) + 60)
    assert LineDetector(DetectorConfig()).process(faint, PAPER_INTRINSICS).found
    # without the twin rejector the grout is a line: the rejector is what rejects it
    assert without(grout, reject_twins=False)


def test_a_tracked_tape_keeps_its_parallel_neighbour() -> None:
    # a loop track's other side in view
    rng = np.random.default_rng(3)
    det = LineDetector(DetectorConfig())
    assert det.process(_bands((0.0,), rng), PAPER_INTRINSICS, stamp=0.0).found
    assert det.process(_bands((0.0, 120.0), rng), PAPER_INTRINSICS, stamp=0.1).found


@finding("a light tape crossing dark grout lines is refused as a twin")
def test_a_light_tape_crossing_dark_grout_is_the_line() -> None:
    rng = np.random.default_rng(3)
    tile = _bands((-90.0, 90.0), rng)
    v, u = np.mgrid[0:480, 0:640]
    c, s = math.cos(math.radians(-50.0)), math.sin(math.radians(-50.0))
    light = np.where(np.abs((u - 319.5) * c + (v - 239.5) * s) <= 4.0, 240, tile).astype(np.uint8)
    result = LineDetector(DetectorConfig(forward_direction=0.0)).process(light, PAPER_INTRINSICS)
    assert result.found and result.polarity == "light", result.reason
    end_a, end_b = (np.array(p) for p in result.endpoints_px)
    tape_dir = (end_b - end_a) / np.linalg.norm(end_b - end_a)
    assert abs(tape_dir @ np.array([-s, c])) > math.cos(math.radians(1.0)), tape_dir


def _grid(crossings: tuple[float, ...], half_width: float,
          rng: np.random.Generator) -> np.ndarray:
    """640x480 floor: a dark 8 px line at 10 deg crossed by lines of ``half_width`` at 100 deg."""
    img = rng.normal(170.0, 3.0, (480, 640))
    along, across = _strip_coordinates((319.5, 239.5), 10.0)
    dark = np.abs(across) <= 4.0
    for at in crossings:
        dark |= np.abs(along - at) <= half_width
    return np.clip(np.where(dark, 60.0 + rng.normal(0.0, 3.0, img.shape), img), 0,
                   255).astype(np.uint8)


def test_a_line_crossed_by_a_family_of_its_like_is_a_grid_not_tape() -> None:
    # Tile grout seen from close by: one line of a family in view (its parallels out of it),
    # crossed by three of the other family, all of the tape's width and contrast.
    rng = np.random.default_rng(5)
    grid = _grid((-220.0, 0.0, 220.0), 4.0, rng)
    result = LineDetector(DetectorConfig()).process(grid, PAPER_INTRINSICS)
    assert not result.found, result
    # without the grid rejector (and the twins', the crossing family is parallel lines too)
    # the grout line is reported
    assert without(grid, reject_grid=False, reject_twins=False)


def test_one_crossing_or_thin_crossings_are_no_grid() -> None:
    # a tape crossed by another tape is no grid, nor are thin crossings (grout under a tape)
    rng = np.random.default_rng(5)
    for img in (_grid((0.0,), 4.0, rng), _grid((-220.0, 0.0, 220.0), 1.0, rng)):
        result = LineDetector(DetectorConfig()).process(img, PAPER_INTRINSICS)
        assert result.found, result.reason
        assert _direction_error_deg(result, 10.0) < 0.1


@pytest.mark.slow
def test_a_frame_is_detected_the_same_way_whatever_came_before() -> None:
    # Hard floor frames seen without the camera height: a bag replayed from any point, or a
    # frame seen after others, gives the measurement of a fresh detector.
    gen = floors.FloorFrames(7)
    frames = [gen.frame(i) for i in (114, 138, 192, 214, 219, 240)]
    inputs = [(f.image.tobytes(), f.width, f.height, f.step, f.encoding,
               CameraIntrinsics.from_camera_info(f.width, f.height, f.k, f.d)) for f in frames]
    fresh = [LineDetector().process_image(*args) for args in inputs]
    seasoned = LineDetector()
    for args in inputs[::-1] + inputs[::2]:
        seasoned.reset()
        seasoned.process_image(*args)
    again = []
    for args in inputs:
        seasoned.reset()
        again.append(seasoned.process_image(*args))
    assert any(m.found for m in fresh)
    assert again == fresh


def test_short_but_clear_segment_keeps_a_high_confidence() -> None:
    rng = np.random.default_rng(3)
    img = np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255).astype(np.uint8)
    img[:240, 316:324] = 40   # 8 px tape from the top edge to the image centre, then it ends
    result = LineDetector().process(img, PAPER_INTRINSICS)
    assert result.found and result.confidence > 0.8, result
    assert abs(result.rho * PX_PER_UNIT - 0.0) < 0.3 and math.degrees(abs(result.theta)) < 0.1
    full = img.copy()
    full[240:, 316:324] = 40
    assert LineDetector().process(full, PAPER_INTRINSICS).confidence > 0.8
    # a seam (2 px) or a plank edge (a step) is no tape, however long and straight
    seam = np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255).astype(np.uint8)
    seam[:, 319:321] = 60
    assert not LineDetector().process(seam, PAPER_INTRINSICS).found
    assert without(seam, reject_thin=False)   # the thin rejector is what rejects the seam
    step = np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255).astype(np.uint8)
    step[:, 320:] = 90
    assert not LineDetector().process(step, PAPER_INTRINSICS).found


def _strip_coordinates(origin: tuple[float, float], angle_deg: float):
    """(along, across) of every pixel of a 640x480 image for a strip through ``origin``."""
    v, u = np.mgrid[0:480, 0:640]
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return (u - origin[0]) * c + (v - origin[1]) * s, -(u - origin[0]) * s + (v - origin[1]) * c


def _direction_error_deg(result, angle_deg: float) -> float:
    end_a, end_b = (np.array(p) for p in result.endpoints_px)
    t = (end_b - end_a) / np.linalg.norm(end_b - end_a)
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return math.degrees(math.asin(min(1.0, abs(t[0] * s - t[1] * c))))


def test_a_blob_far_along_a_short_tape_does_not_turn_its_line() -> None:
    # The tape ends 40 px before the image centre; a shadow's tip (a thin dark wedge) lies on
    # its line 220 px further on, half a width off it: the robust fit leaves it out.
    rng = np.random.default_rng(5)
    img = np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255)
    along, across = _strip_coordinates((319.5, 239.5), 20.0)
    tape = (np.abs(across) <= 4.0) & (along <= -40.0)
    wedge = (along >= 180.0) & (along <= 215.0) & (np.abs(across - 5.0) <= (along - 180.0) * 0.15)
    img = np.where(tape | wedge, 55.0, img).astype(np.uint8)
    result = LineDetector(DetectorConfig(forward_direction=0.0)).process(img, PAPER_INTRINSICS)
    assert result.found, result.reason
    assert _direction_error_deg(result, 20.0) < 0.05
    assert abs(result.rho * PX_PER_UNIT) < 0.2


def _broken_tape_and_branch() -> np.ndarray:
    """Draw a tape broken into pieces (worn, or crossed by things) and a clean branch off it."""
    rng = np.random.default_rng(4)
    img = np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255)
    along, across = _strip_coordinates((319.5, 239.5), 20.0)
    gaps = np.zeros(along.shape, bool)
    for gap in (-200.0, -70.0, 60.0, 190.0):
        gaps |= np.abs(along - gap) <= 12.0
    branch_along, branch_across = _strip_coordinates((250.0, 230.0), 80.0)
    branch = (np.abs(branch_across) <= 4.0) & (branch_along >= 0.0) & (branch_along <= 230.0)
    return np.where(((np.abs(across) <= 4.0) & ~gaps) | branch, 50.0, img).astype(np.uint8)


def test_a_short_branch_gives_way_to_the_longer_tape_it_leaves() -> None:
    # the branch is longer than each piece of the tape: the tape is the longer line
    result = LineDetector(DetectorConfig(forward_direction=0.0)).process(
        _broken_tape_and_branch(), PAPER_INTRINSICS)
    assert result.found and result.confidence > 0.8, result.reason
    assert _direction_error_deg(result, 20.0) < 0.1


@finding("of a tape broken by four gaps only 338 px of 550 are the line (the pieces not joined)")
def test_a_broken_tape_is_one_line_across_its_gaps() -> None:
    result = LineDetector(DetectorConfig(forward_direction=0.0)).process(
        _broken_tape_and_branch(), PAPER_INTRINSICS)
    assert result.support_px > 500.0


@pytest.mark.slow
@pytest.mark.parametrize("seed, index", [
    (13, 140), (13, 18), (11, 133), (13, 253),
    *(pytest.param(seed, index, marks=finding("outside the hit limits"))
      for seed, index in ((7, 99), (12, 270))),
])
def test_hard_benchmark_frames_are_read_within_the_hit_limits(seed: int, index: int) -> None:
    # floors benchmark frames read with paper.yaml as shipped: a faint tape beside a short
    # crossing one (13, 140), short segments and wide tapes (the others)
    from bench import bench_detector_floors as bench

    values = bench.load_yaml_section(bench.ROOT / "config" / "paper.yaml")
    frame = bench.FloorFrames(seed).frame(index)
    line, _, _ = bench.make_detector(bench.ld, values)(frame)
    assert line is not None, frame.index
    angle, offset = bench.errors(line, frame)
    assert angle <= bench.HIT_DEG and offset <= bench.HIT_PX, (angle, offset)


@pytest.mark.slow
def test_per_camera_work_is_done_at_camera_info_time(monkeypatch) -> None:
    calls = []
    original = floor_view.plan_floor

    def counting(*args, **kwargs):
        calls.append(args[0])
        return original(*args, **kwargs)

    from visionpf_ros.core.vision import detector

    monkeypatch.setattr(detector, "plan_floor", counting)
    intr = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5, (-0.02, 0.001, 0.0, 0.0, 0.0))
    pose = pose_for_features(0.8, 0.4)
    img = render(*pose, "default", intrinsics=intr)
    det = LineDetector(DetectorConfig(forward_direction=0.4))
    det.prepare(intr)
    assert len(calls) == 1
    result = det.process(img, intr)
    assert result.found and len(calls) == 1   # the image path reuses the prepared view
    rho_px, theta_deg = errors_px_deg(result, pose)
    assert rho_px < 0.5 and theta_deg < 0.2
    # same camera, a parameter that leaves the view as it is
    det.config = DetectorConfig(forward_direction=0.4, min_confidence=0.6)
    det.process(img, intr)
    assert len(calls) == 1
    other = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5, (-0.03, 0.001, 0.0, 0.0, 0.0))
    det.prepare(other)
    assert len(calls) == 2
    # a camera the detector was never told about is prepared on its first frame
    fresh = LineDetector(DetectorConfig(forward_direction=0.4))
    assert fresh.process(img, intr).found and len(calls) == 3


def test_simulator_frames_are_read_as_with_the_explicit_paper_settings() -> None:
    """Auto polarity and channel: the same lines as told dark and grey, bit for bit."""
    explicit = LineDetector(DetectorConfig(polarity="dark", color_channel="gray"))
    auto = LineDetector(DetectorConfig())
    rng = np.random.default_rng(11)
    for i in range(40):
        pose = pose_with_features(rng, max_rho=1.6)
        img = render(*pose, "default")
        a = auto.process(img, PAPER_INTRINSICS, stamp=0.1 * i)
        e = explicit.process(img, PAPER_INTRINSICS, stamp=0.1 * i)
        assert a.found == e.found and a.polarity in ("dark", "")
        if a.found:
            assert (a.rho, a.theta) == (e.rho, e.theta)
