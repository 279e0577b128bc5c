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
Detector defaults that work without per-floor settings.

Automatic polarity and colour channel (stable while tracking), tape width from metres, no false
line on textured floors without tape, confidence of short segments, per-camera preparation, and
the simulator's frames read exactly as with the explicit paper settings.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from _detector_helpers import (PAPER_INTRINSICS, PX_PER_UNIT, angle_error, pose_for_features,
                               pose_with_features, render, true_features)
from sim_node import floors
from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.vision.line_detection import (detector, DetectorConfig, evidence,
                                                     LineDetector)

LIGHT_ON_DARK = dict(tape_intensity=225.0, floor_intensity=70.0, floor_contrast=12.0)
# orange tape on a grey floor of the same luma (0.299 R + 0.587 G + 0.114 B = 152.6)
ORANGE_ON_GREY = dict(tape_color_rgb=(220.0, 140.0, 40.0), floor_color_rgb=(153.0, 153.0, 153.0),
                      floor_contrast=8.0)


def errors_px_deg(result, pose) -> tuple[float, float]:
    rho, theta = true_features(*pose)
    return abs(result.rho - rho) * PX_PER_UNIT, math.degrees(angle_error(result.theta, theta))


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
        dark = det.process(render(*pose, "default"), PAPER_INTRINSICS)
        assert dark.found and dark.polarity == "dark"
    # the manual setting still applies
    pose = pose_for_features(0.2, 0.4)
    forced = LineDetector(DetectorConfig(polarity="dark", forward_direction=0.4))
    assert not forced.process(render(*pose, "default", **LIGHT_ON_DARK), PAPER_INTRINSICS).found


def test_auto_polarity_is_kept_while_tracking() -> None:
    det = LineDetector(DetectorConfig(forward_direction=0.3))
    results = [det.process(render(*pose_for_features(0.3 + 0.02 * i, 0.3 + 0.03 * i), "default",
                                  **LIGHT_ON_DARK), PAPER_INTRINSICS, stamp=0.1 * i)
               for i in range(6)]
    assert all(r.found and r.polarity == "light" for r in results)
    # the first frame searched (dark first), the tracked ones start with the tape's polarity
    assert results[0].hypotheses == 2 and all(r.hypotheses == 1 for r in results[1:])
    det.reset()
    assert det.process(render(*pose_for_features(0.3, 0.3), "default"),
                       PAPER_INTRINSICS).polarity == "dark"


def test_a_tracked_line_needs_min_confidence_only_a_new_one_the_search() -> None:
    # a faint tape: 0.68, below the 0.9 that ends the search on a new line
    faint = dict(tape_intensity=151.0, floor_intensity=170.0, floor_contrast=8.0,
                 noise_sigma=8.0)
    pose = pose_for_features(0.1, 0.5)
    frame = render(*pose, "default", **faint)
    det = LineDetector(DetectorConfig(forward_direction=0.5))
    new = det.process(frame, PAPER_INTRINSICS, stamp=0.0)
    assert new.found and 0.5 < new.confidence < 0.9 and new.hypotheses == 2
    # the next frame: the line continues the tracked one, so the first hypothesis ends it
    moved = pose_for_features(0.12, 0.52)
    tracked = det.process(render(*moved, "default", **faint), PAPER_INTRINSICS, stamp=0.1)
    assert tracked.found and tracked.hypotheses == 1
    rho_px, theta_deg = errors_px_deg(tracked, moved)
    assert rho_px < 0.5 and theta_deg < 0.1
    # tracking a line far from it, the faint one is new: the search goes on
    other = LineDetector(DetectorConfig(forward_direction=0.5))
    assert other.process(render(*pose_for_features(-0.5, -0.6)), PAPER_INTRINSICS,
                         stamp=0.0).found
    far = other.process(frame, PAPER_INTRINSICS, stamp=0.1)
    assert far.found and far.hypotheses == 2 and far.confidence == new.confidence


def test_auto_colour_channel_finds_a_tape_of_the_floor_luma() -> None:
    pose = pose_for_features(0.4, -0.6)
    frame = render(*pose, "default", encoding="rgb8", **ORANGE_ON_GREY)
    luma_only = LineDetector(DetectorConfig(color_channel="gray", forward_direction=-0.6))
    assert not luma_only.process(frame, PAPER_INTRINSICS, channel_order="rgb").found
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


def test_tape_width_from_metres_focal_length_and_camera_height() -> None:
    cfg = DetectorConfig(tape_width_m=0.05, camera_height=0.5)
    assert cfg.tape_width_in_pixels(PAPER_INTRINSICS) == pytest.approx(16.0)
    assert DetectorConfig().tape_width_in_pixels(PAPER_INTRINSICS) == 8.0   # exactly the paper's
    wide = CameraIntrinsics(1280, 720, 640.0, 640.0, 639.5, 359.5)
    assert DetectorConfig(camera_height=0.8).tape_width_in_pixels(wide) == pytest.approx(40.0)
    assert DetectorConfig(tape_width_px=12.0, camera_height=0.5).tape_width_in_pixels(wide) == 12.0
    with pytest.raises(ValueError, match="tape_width_m"):
        DetectorConfig(tape_width_m=-0.05)
    with pytest.raises(ValueError, match="camera_height"):
        DetectorConfig(camera_height=0.0)
    # a 0.1 m tape seen from 1 m is 16 px: found with the right width, missed with the wrong one
    pose = pose_for_features(0.25, 0.5)
    img = render(*pose, "default", tape_width=0.1)
    right = LineDetector(DetectorConfig(tape_width_m=0.1, forward_direction=0.5))
    right = right.process(img, PAPER_INTRINSICS)
    assert right.found and abs(right.width_px - 16.0) < 3.0
    rho_px, theta_deg = errors_px_deg(right, pose)
    assert rho_px < 0.3 and theta_deg < 0.05


def _no_tape_frames(count: int):
    gen = floors.FloorFrames(floors.DEV_SEED)
    frames, index = [], 0
    while len(frames) < count:
        if np.random.default_rng((floors.DEV_SEED, index)).uniform() < gen.no_tape_fraction:
            frames.append(gen.frame(index))
        index += 1
    return frames


@pytest.mark.slow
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


@pytest.mark.slow
def test_a_grout_line_in_the_colour_projection_is_no_tape(monkeypatch) -> None:
    # frame 182 of the benchmark's dev seed: tiles, no tape, 1280x720 bgr8. Projected on the
    # colour direction fitted to the best line's own colours, a grout line stands out, but it is
    # no wider than the cross-sections' core (5/8 of the tape's width)
    f = floors.FloorFrames(1).frame(182)
    assert not f.has_tape and f.info["floor"] == "tiles"
    intr = CameraIntrinsics.from_camera_info(f.width, f.height, f.k, f.d)

    def detect():
        det = LineDetector(DetectorConfig(camera_height=f.camera_height))
        return det, det.process_image(f.image.tobytes(), f.width, f.height, f.step, f.encoding,
                                      intr)
    assert not detect()[1].found
    monkeypatch.setattr(detector, "_PROJECTION_MIN_WIDTH", 0.0)
    # the grout grid's parallel lines reject it too: only the width rule is tested here
    monkeypatch.setattr(detector, "has_parallel_twin", lambda *args: False)
    det, grout = detect()
    assert grout.found and grout.channel == "colour", grout.reason
    assert grout.width_px < 0.66 * det.config.tape_width_in_pixels(intr)


def _bands(offsets_px: tuple[float, ...], rng: np.random.Generator) -> np.ndarray:
    """640x480 grey floor with dark 8 px bands (the paper camera's tape) at 20 deg."""
    img = rng.normal(170.0, 3.0, (480, 640))
    v, u = np.mgrid[0:480, 0:640]
    across = (u - 319.5) * math.cos(math.radians(20.0)) + (v - 239.5) * math.sin(
        math.radians(20.0))
    for off in offsets_px:
        img = np.where(np.abs(across - off) <= 4.0, 60.0 + rng.normal(0.0, 3.0, img.shape), img)
    return np.clip(img, 0, 255).astype(np.uint8)


def test_a_family_of_parallel_lines_is_floor_structure_not_tape(monkeypatch) -> None:
    rng = np.random.default_rng(3)
    single = _bands((0.0,), rng)
    grout = _bands((-160.0, 0.0, 160.0), rng)     # tile grout of the tape's width
    pair = _bands((0.0, 120.0), rng)
    assert LineDetector(DetectorConfig()).process(single, PAPER_INTRINSICS).found
    for img in (grout, pair):
        result = LineDetector(DetectorConfig()).process(img, PAPER_INTRINSICS)
        assert not result.found and "parallel" in result.reason, result.reason
    # a twin narrower or fainter than the line is no twin: seams beside a tape
    faint = np.minimum(single, _bands((120.0,), rng) + 60)
    assert LineDetector(DetectorConfig()).process(faint, PAPER_INTRINSICS).found
    # a tracked tape keeps its parallel neighbour (a loop track's other side in view)
    det = LineDetector(DetectorConfig())
    assert det.process(single, PAPER_INTRINSICS, stamp=0.0).found
    assert det.process(pair, PAPER_INTRINSICS, stamp=0.1).found
    # a light tape crossing dark grout lines: the grout convinces no one, the search goes on
    # to the light hypothesis and its tape
    tile = _bands((-90.0, 90.0), rng)
    v, u = np.mgrid[0:480, 0:640]
    c, s = math.cos(math.radians(-50.0)), math.sin(math.radians(-50.0))
    light = np.where(np.abs((u - 319.5) * c + (v - 239.5) * s) <= 4.0, 240, tile).astype(np.uint8)
    result = LineDetector(DetectorConfig(forward_direction=0.0)).process(light, PAPER_INTRINSICS)
    assert result.found and result.polarity == "light", result.reason
    end_a, end_b = (np.array(p) for p in result.endpoints_px)
    tape_dir = (end_b - end_a) / np.linalg.norm(end_b - end_a)
    assert abs(tape_dir @ np.array([-s, c])) > math.cos(math.radians(1.0)), tape_dir
    # without the check the grout is a line: the check is what rejects it
    monkeypatch.setattr(detector, "has_parallel_twin", lambda *args: False)
    assert LineDetector(DetectorConfig()).process(grout, PAPER_INTRINSICS).found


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


def test_a_line_crossed_by_a_family_of_its_like_is_a_grid_not_tape(monkeypatch) -> None:
    # Tile grout seen from close by: one line of a family in view (its parallels out of it),
    # crossed by three of the other family, all of the tape's width and contrast.
    rng = np.random.default_rng(5)
    grid = _grid((-220.0, 0.0, 220.0), 4.0, rng)
    result = LineDetector(DetectorConfig()).process(grid, PAPER_INTRINSICS)
    assert not result.found and "grid" in result.reason, result.reason
    # one crossing (a tape crossed by another tape) is no grid, nor are thin crossings (grout
    # under a tape)
    for img in (_grid((0.0,), 4.0, rng), _grid((-220.0, 0.0, 220.0), 1.0, rng)):
        result = LineDetector(DetectorConfig()).process(img, PAPER_INTRINSICS)
        assert result.found, result.reason
    assert _direction_error_deg(result, 10.0) < 0.1
    # without the check the grout line is reported
    monkeypatch.setattr(evidence, "_GRID_CROSSINGS", 99)
    result = LineDetector(DetectorConfig()).process(grid, PAPER_INTRINSICS)
    assert result.found and _direction_error_deg(result, 10.0) < 0.1


@pytest.mark.slow
def test_a_frame_is_detected_the_same_way_whatever_came_before() -> None:
    # Hard floor frames seen without the camera height (RANSAC on cluttered components, the width
    # search): a bag replayed from any point, or a frame seen after others, gives the measurement
    # of a fresh detector. (With a random generator carried from frame to frame, several of these
    # came out differently depending on the frames before them.)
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


def test_a_blob_far_along_a_short_tape_does_not_turn_its_line(monkeypatch) -> None:
    # The tape ends 40 px before the image centre; a shadow's tip (a thin dark wedge) lies on
    # its line 220 px further on, half a width off it: the fit leaves it out.
    rng = np.random.default_rng(5)
    img = np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255)
    along, across = _strip_coordinates((319.5, 239.5), 20.0)
    tape = (np.abs(across) <= 4.0) & (along <= -40.0)
    wedge = (along >= 180.0) & (along <= 215.0) & (np.abs(across - 5.0) <= (along - 180.0) * 0.15)
    img = np.where(tape | wedge, 55.0, img).astype(np.uint8)
    config = DetectorConfig(forward_direction=0.0)
    result = LineDetector(config).process(img, PAPER_INTRINSICS)
    assert result.found, result.reason
    assert _direction_error_deg(result, 20.0) < 0.05
    assert abs(result.rho * PX_PER_UNIT) < 0.2
    # with every piece of the band in the fit, the wedge turns the line
    monkeypatch.setattr(detector, "same_tape", lambda *args: None)
    assert _direction_error_deg(LineDetector(config).process(img, PAPER_INTRINSICS), 20.0) > 0.2


def test_a_short_branch_gives_way_to_the_longer_tape_it_leaves(monkeypatch) -> None:
    # A tape broken into pieces (worn, or crossed by things on the floor) and a clean branch
    # longer than each piece: the branch is the first convincing line, the tape the longer one.
    rng = np.random.default_rng(4)
    img = np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255)
    along, across = _strip_coordinates((319.5, 239.5), 20.0)
    gaps = np.zeros(along.shape, bool)
    for gap in (-200.0, -70.0, 60.0, 190.0):
        gaps |= np.abs(along - gap) <= 12.0
    branch_along, branch_across = _strip_coordinates((250.0, 230.0), 80.0)
    branch = (np.abs(branch_across) <= 4.0) & (branch_along >= 0.0) & (branch_along <= 230.0)
    img = np.where(((np.abs(across) <= 4.0) & ~gaps) | branch, 50.0, img).astype(np.uint8)
    config = DetectorConfig(forward_direction=0.0)
    result = LineDetector(config).process(img, PAPER_INTRINSICS)
    assert result.found and result.confidence > 0.9, result.reason
    assert _direction_error_deg(result, 20.0) < 0.1 and result.support_px > 500.0
    # the search's own choice is the branch
    monkeypatch.setattr(LineDetector, "_longer_line", staticmethod(lambda *args: None))
    branch_result = LineDetector(config).process(img, PAPER_INTRINSICS)
    assert branch_result.found and _direction_error_deg(branch_result, 80.0) < 1.0


@pytest.mark.slow
def test_a_longer_tape_examined_before_a_short_branch_is_preferred(monkeypatch) -> None:
    # A floors benchmark frame: a faint tape measured a little wide (0.89) ended no search; a
    # short crossing tape of another hypothesis did (0.94). The longer one is the tape. (The
    # second look at the faint tape's own width, during the first search, finds it too: without
    # that look the longer line must.)
    from bench import bench_detector_floors as bench

    values = bench.load_yaml_section(bench.ROOT / "config" / "paper.yaml")
    frame = bench.FloorFrames(13).frame(140)

    def error_deg() -> float:
        line, _, _ = bench.make_detector(bench.ld, values)(frame)
        assert line is not None
        return bench.errors(line, frame)[0]

    assert error_deg() < 0.5
    monkeypatch.setattr(detector, "_EARLY_LOG_CNR", math.inf)
    assert error_deg() < 0.5
    monkeypatch.setattr(LineDetector, "_longer_line", staticmethod(lambda *args: None))
    assert error_deg() > 20.0   # the crossing tape


@pytest.mark.slow
def test_an_imprecise_pixel_fit_is_re_fitted_at_full_resolution(monkeypatch) -> None:
    # Floors benchmark frames of short segments (a tape that ends) or of wide tapes processed at
    # 1/4-1/8 resolution, read with the camera height: the pixel fit alone misses the tape by
    # 0.7-1.6 deg, the centres of full-resolution sections put the line within the hit limits.
    from bench import bench_detector_floors as bench

    values = bench.load_yaml_section(bench.ROOT / "config" / "paper.yaml")
    frames = [bench.FloorFrames(seed).frame(index)
              for seed, index in ((7, 99), (11, 133), (12, 270), (13, 18), (13, 253))]

    def errors() -> list[tuple[float, float]]:
        detect = bench.make_detector(bench.ld, values)
        out = []
        for frame in frames:
            line, _, _ = detect(frame)
            assert line is not None, frame.index
            out.append(bench.errors(line, frame))
        return out

    precise = errors()
    assert all(angle <= 0.3 and offset <= 1.0 for angle, offset in precise), precise
    monkeypatch.setattr(LineDetector, "_precise_line", lambda self, *args: None)
    pixel_fit = errors()
    assert all(angle > 0.5 for angle, _ in pixel_fit), pixel_fit


@pytest.mark.slow
def test_per_camera_work_is_done_at_camera_info_time(monkeypatch) -> None:
    calls = []
    original = detector.undistortion_table

    def counting(*args, **kwargs):
        calls.append(args[0])
        return original(*args, **kwargs)

    monkeypatch.setattr(detector, "undistortion_table", counting)
    intr = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5, (-0.02, 0.001, 0.0, 0.0, 0.0))
    pose = pose_for_features(0.8, 0.4)
    img = render(*pose, "default", intrinsics=intr)
    det = LineDetector(DetectorConfig(forward_direction=0.4))
    det.prepare(intr)
    assert len(calls) == 1
    result = det.process(img, intr)
    assert result.found and len(calls) == 1   # the image path reuses the prepared table
    rho_px, theta_deg = errors_px_deg(result, pose)
    assert rho_px < 0.5 and theta_deg < 0.2
    # same camera, same scale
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
    """Auto polarity, width from metres, auto scale and length: the same lines, bit for bit."""
    explicit = LineDetector(DetectorConfig(polarity="dark", tape_width_px=8.0, downsample=1,
                                           min_length_px=40.0, color_channel="gray"))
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
