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
A tape that ends in view (issue 28, round 5): its cut end and the chord it can cover.

A downward camera 1 m up (160 px/m) over a plain floor with noise: a 5 cm tape comes in at
the image's bottom edge and ends in view. Its end is a cut (``tape.ends.cut_ends``), so its
length evidence is measured against the view's chord up to that end (``chord_to_end``): a
faint one is found, with its line and the distance to its end, where against the whole chord
it scored below ``min_confidence``. An object over the tape, a tape running on past the
candidate, a blob and a tape running out of the view have no cut end that counts.
"""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.vision import detector as detector_module
from visionpf_ros.core.vision.config import DetectorConfig
from visionpf_ros.core.vision.detector import LineDetector
from visionpf_ros.core.vision.tape import FloorView, TUNING
from visionpf_ros.core.vision.tape.curve import sample_many
from visionpf_ros.core.vision.tape.ends import chord_to_end, cut_ends, past_end
from visionpf_ros.core.vision.tape.finder import _fit
from visionpf_ros.core.vision.tape.ridges import Pyramid

PAPER = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
PX_PER_M = 160.0
TAPE_PX = 8.0                       # 5 cm at 160 px/m


def frame(top: float, seed: int, box: tuple[float, float] | None = None,
          offset_m: float = 0.02, tape: float = 40.0) -> np.ndarray:
    """
    Return a plain floor (grey 170, noise 3) and a tape (grey ``tape``) from the bottom to row top.

    The tape runs up the image (the robot's axis), ``offset_m`` left of it; ``box`` (row
    from, row to): a flat grey object (level 120) over the tape across those rows.
    """
    rng = np.random.default_rng(seed)
    floor = 170.0 + rng.normal(0.0, 3.0, (480, 640))
    mask = np.zeros((480 * 4, 640 * 4), np.uint8)     # drawn at 4x for sub-pixel edges
    u = 319.5 - offset_m * PX_PER_M
    x0, x1 = int(round(4 * (u - TAPE_PX / 2 + 0.5))), int(round(4 * (u + TAPE_PX / 2 + 0.5)))
    cv2.rectangle(mask, (x0, int(round(4 * (top + 0.5)))), (x1 - 1, 4 * 480), 255, -1)
    share = cv2.resize(mask.astype(np.float32) / 255.0, (640, 480), interpolation=cv2.INTER_AREA)
    image = floor * (1.0 - share) + tape * share
    if box is not None:
        image[int(box[0]):int(box[1]), 200:440] = 120.0
    return np.clip(image, 0, 255).astype(np.uint8)


def view_of(image: np.ndarray) -> FloorView:
    h, w = image.shape
    mpx = 1.0 / PX_PER_M
    return FloorView(image, np.ones((h, w), bool), mpx, ((h - 1) / 2 * mpx, (w - 1) / 2 * mpx))


def vertical_candidate(v_from: float, v_to: float, u: float = 319.5 - 0.02 * PX_PER_M):
    """Return one candidate's stations and tangents (1, K, 2) on a vertical line, v_from up."""
    v = np.linspace(v_from, v_to, 64)
    pts = np.column_stack((np.full_like(v, u), v))
    curve = _fit(pts, np.ones(len(pts)), TAPE_PX, TUNING)
    centres, tangents = sample_many([curve], TUNING.stations)
    if centres[0, 0, 1] < centres[0, -1, 1]:         # first station at the bottom
        centres, tangents = centres[:, ::-1], -tangents[:, ::-1]
    return centres, tangents


def cut_of(image: np.ndarray, v_from: float, v_to: float) -> np.ndarray:
    centres, tangents = vertical_candidate(v_from, v_to)
    view = view_of(image)
    return cut_ends(Pyramid(image.astype(np.float32)), np.zeros(1, int), centres, tangents,
                    np.array([TAPE_PX]), np.array([1]), np.array([130.0]), view.valid,
                    TUNING)[0]


@pytest.mark.parametrize("seed", [1, 2])
def test_a_tape_ending_on_the_floor_has_a_cut_end_and_its_edge_end_none(seed) -> None:
    image = frame(200.0, seed)
    bottom, top = cut_of(image, 478.0, 201.0)
    assert top                 # floor past it
    assert not bottom          # the view's edge: nothing seen past it


@pytest.mark.parametrize("seed", [1, 2])
def test_an_object_over_the_tape_is_no_end(seed) -> None:
    # the tape runs on under a grey box from row 230 to 120 (and beyond it to the top)
    image = frame(0.0, seed, box=(120.0, 230.0))
    assert not cut_of(image, 478.0, 232.0)[1]


@pytest.mark.parametrize("seed", [1, 2])
def test_a_tape_running_on_past_the_candidate_is_no_end(seed) -> None:
    # the candidate stops half way up a tape that goes on: tape past it, no cut
    image = frame(0.0, seed)
    assert not cut_of(image, 478.0, 240.0)[1]


def test_a_blob_a_few_widths_long_has_no_cut_end() -> None:
    # 40 px of tape, 5 widths: a tape for end_min_length_widths 4, a blob for 6
    image = frame(440.0, 1)
    short = dataclasses.replace(TUNING, end_min_length_widths=6.0)
    centres, tangents = vertical_candidate(478.0, 441.0)
    view = view_of(image)
    args = (Pyramid(image.astype(np.float32)), np.zeros(1, int), centres, tangents,
            np.array([TAPE_PX]), np.array([1]), np.array([130.0]), view.valid)
    assert cut_ends(*args, TUNING)[0, 1]
    assert not cut_ends(*args, short)[0, 1]


def test_past_end_follows_the_curve_s_last_bend() -> None:
    # a quarter circle of radius 100 px, centre (0, 0), from (100, 0) to (0, 100)
    phi = np.linspace(0.0, 0.5 * math.pi, 16)
    centres = np.column_stack((100 * np.cos(phi), 100 * np.sin(phi)))[None]
    tangents = np.column_stack((-np.sin(phi), np.cos(phi)))[None]
    points, directions = past_end(centres, tangents, np.array([[-10.0, 20.0, 50.0]]))
    assert np.hypot(*points[0].T) == pytest.approx(100.0, abs=0.5)   # on the same circle
    assert np.arctan2(points[0, :, 1], points[0, :, 0]) == pytest.approx(
        0.5 * math.pi + np.array([-0.1, 0.2, 0.5]), abs=0.01)
    assert directions[0, 1] == pytest.approx([-math.cos(0.2), -math.sin(0.2)], abs=0.01)


def test_the_chord_stops_at_a_cut_end_only_when_the_other_end_is_at_the_edge() -> None:
    chord, length = np.array([480.0, 480.0, 480.0]), np.array([280.0, 200.0, 280.0])
    gaps = np.array([[0.0, 200.0], [80.0, 200.0], [0.0, 200.0]])
    cut = np.array([[False, True], [False, True], [False, False]])
    got = chord_to_end(chord, length, gaps, cut, np.full(3, 16.0))
    assert got == pytest.approx([280.0, 480.0, 480.0])   # at the edge / inside / not cut
    # a piece shorter than half the view's chord next to its edge keeps half of it
    short = chord_to_end(chord[:1], np.array([60.0]), np.array([[0.0, 420.0]]), cut[:1],
                         np.full(1, 16.0), least=TUNING.end_min_chord_share)
    assert TUNING.end_min_chord_share == 0.5 and short == pytest.approx([240.0])


def detector() -> LineDetector:
    d = LineDetector(DetectorConfig(tape_width_m=0.05, camera_height=1.0))
    d.prepare(PAPER)
    return d


FAINT = 150.0      # a tape 20 grey levels darker than the floor (noise 3)


@pytest.mark.parametrize("end_ahead_m, seed", [(0.1, 1), (0.3, 2), (0.6, 3)])
def test_a_faint_tape_ending_in_view_is_found_with_its_line_and_end(end_ahead_m, seed) -> None:
    image = frame(239.5 - end_ahead_m * PX_PER_M, seed, tape=FAINT)
    d = detector()
    found = d.process(image, PAPER, 0.0, "rgb")
    assert found.found, found.reason
    # the tape: 2 cm left of the optical axis, along the robot's axis (rho = 0.02 at 1 m)
    assert found.rho == pytest.approx(0.02, abs=0.5 / PX_PER_M)
    assert found.theta == pytest.approx(0.0, abs=math.radians(0.5))
    assert d.last_curve.end_distance_m == pytest.approx(end_ahead_m, abs=0.005)
    assert d.last_curve.visible_length_m == pytest.approx(end_ahead_m, abs=0.005)


@pytest.mark.parametrize("seed", [1, 2])
def test_without_the_end_s_chord_the_same_tape_scores_below_min_confidence(
        seed, monkeypatch) -> None:
    # what chord_to_end does: against the view's whole chord, the length evidence of a faint
    # tape ending 0.25 m ahead (half the chord) scores it below min_confidence 0.5
    image = frame(239.5 - 0.25 * PX_PER_M, seed, tape=FAINT)
    on = detector().process(image, PAPER, 0.0, "rgb")
    monkeypatch.setattr(detector_module, "TUNING",
                        dataclasses.replace(TUNING, chord_to_end=False))
    off = detector().process(image, PAPER, 0.0, "rgb")
    assert on.found and on.confidence >= 0.7
    assert not off.found and "confidence" in off.reason


@pytest.mark.parametrize("seed", [1, 2])
def test_a_shadow_past_the_end_is_no_tape(seed) -> None:
    # the floor past the tape's end (0.25 m ahead) lies in a shadow as dark as half way to
    # the tape: against the floor at the start it would read as tape going on to the edge
    image = frame(239.5 - 0.25 * PX_PER_M, seed).astype(float)
    image[:190] *= 0.6
    d = detector()
    found = d.process(np.clip(image, 0, 255).astype(np.uint8), PAPER, 0.0, "rgb")
    assert found.found, found.reason
    assert d.last_curve.end_distance_m == pytest.approx(0.25, abs=0.01)
