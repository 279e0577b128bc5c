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

"""The tape finder end to end: widths, polarities, colours, curves, ends, noise, priors, tracking.

Frames are drawn here: a floor view of a downward camera without distortion is the camera
image (metres per pixel = height / f, origin at the image centre). A tape is its centreline
drawn with its width on a 4x finer canvas and averaged down (anti-aliased edges).
"""

import dataclasses

import cv2
import numpy as np
import pytest

from visionpf_ros.core.vision.tape import FloorView, TapePrior, Track, TUNING, find_tape

MPX = 0.002       # 640 x 480 px = 1.28 m x 0.96 m of floor
SUPER = 4


def view_of(image: np.ndarray, mpx: float = MPX) -> FloorView:
    """Return the floor view of a downward camera's undistorted image."""
    h, w = image.shape[:2]
    return FloorView(image, np.ones((h, w), bool), mpx, ((h - 1) / 2 * mpx, (w - 1) / 2 * mpx))


def draw(centreline_px: np.ndarray, width_px: float, shape=(480, 640), floor=170.0,
         tape=40.0, noise=3.0, seed=0) -> np.ndarray:
    """Return a grey floor with a tape of ``width_px`` along the (N, 2) (u, v) centreline."""
    h, w = shape
    canvas = np.zeros((h * SUPER, w * SUPER), np.uint8)
    pts = np.round((np.asarray(centreline_px) + 0.5) * SUPER - 0.5).astype(np.int32)
    cv2.polylines(canvas, [pts], False, 255, max(int(round(width_px * SUPER)), 1), cv2.LINE_8)
    cover = cv2.resize(canvas.astype(np.float32) / 255, (w, h), interpolation=cv2.INTER_AREA)
    img = floor + cover * (tape - floor)
    img = img + np.random.default_rng(seed).normal(0, noise, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def straight(angle_deg: float, offset: float = 0.0, shape=(480, 640), length=2000.0):
    """Return the end points of a straight centreline through the centre (+ offset across)."""
    h, w = shape
    t = np.array([np.sin(np.radians(angle_deg)), -np.cos(np.radians(angle_deg))])
    n = np.array([-t[1], t[0]])
    c = np.array([(w - 1) / 2, (h - 1) / 2]) + offset * n
    return np.array([c - length / 2 * t, c + length / 2 * t])


def line_errors(curve, view, truth_px):
    """Return (angle error [deg], offset at the image centre [px]) of a straight result."""
    px = view.to_pixels(curve.points_m)
    d = px[-1] - px[0]
    a, b = truth_px
    t = (b - a) / np.linalg.norm(b - a)
    ang = np.degrees(np.arccos(min(1.0, abs(d @ t) / np.linalg.norm(d))))
    n = np.array([-t[1], t[0]])
    h, w = view.valid.shape
    c = np.array([(w - 1) / 2, (h - 1) / 2])
    foot = a + ((c - a) @ t) * t
    near = px[np.argmin(np.abs((px - foot) @ t))]
    return ang, abs(float((near - foot) @ n))


@pytest.mark.parametrize('width', [3.0, 8.0, 20.0, 60.0, 110.0])
@pytest.mark.parametrize('dark', [True, False])
def test_a_straight_tape_of_any_width_and_either_polarity_is_found(width, dark):
    truth = straight(25.0 if dark else -40.0, offset=17.0)
    img = draw(truth, width, floor=170.0 if dark else 60.0, tape=40.0 if dark else 220.0)
    view = view_of(img)
    curve, track, why = find_tape(view, TapePrior(), None)
    assert curve is not None, why
    ang, off = line_errors(curve, view, truth)
    assert ang < 0.5 and off < 1.0
    assert curve.polarity == ('dark' if dark else 'light')
    assert curve.width_m / MPX == pytest.approx(width, rel=0.15, abs=1.0)
    assert curve.confidence >= TUNING.accept and not curve.ends_in_view


def test_a_coloured_tape_without_grey_contrast_is_found_in_a_colour_channel():
    truth = straight(10.0)
    cover = draw(truth, 16.0, floor=0.0, tape=255.0, noise=0.0).astype(np.float32) / 255
    floor = np.array([120.0, 120.0, 120.0])               # BGR, luma 120
    tape = np.array([40.0, 95.0, 210.0])                  # BGR, luma 123
    img = floor + cover[..., None] * (tape - floor)
    img = np.clip(img + np.random.default_rng(1).normal(0, 2, img.shape), 0, 255)
    view = view_of(img.astype(np.uint8))
    curve, _, why = find_tape(view, TapePrior(), None)
    assert curve is not None, why
    assert curve.channel in ('red', 'blue')
    assert line_errors(curve, view, truth)[0] < 1.0


def _arc(centre, radius, a0, a1, count=200):
    a = np.linspace(np.radians(a0), np.radians(a1), count)
    return np.column_stack((centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)))


@pytest.mark.parametrize('radius_m', [0.3, 0.6])
def test_an_arc_is_followed_along_its_bend(radius_m):
    r = radius_m / MPX
    # the arc enters at the bottom of the view and bends to the right
    centre = np.array([320 + r, 560.0])
    path = _arc(centre, r, 180, 180 + np.degrees(520 / r))
    view = view_of(draw(path, 20.0))
    curve, _, why = find_tape(view, TapePrior(), None)
    assert curve is not None, why
    px = view.to_pixels(curve.points_m)
    dist = np.abs(np.linalg.norm(px - centre, axis=1) - r)
    assert np.median(dist) < 1.5 and dist.max() < 0.2 * 20.0   # a fifth of the width
    chord = px[-1] - px[0]
    normal = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
    assert np.abs((px - px[0]) @ normal).max() > 20       # the bend is in the result
    assert curve.points_m[-1, 0] > curve.points_m[0, 0]   # ordered along travel (forward)


def test_an_s_bend_is_one_smooth_centreline():
    first = _arc(np.array([170.0, 480.0]), 150, 0, -60)
    end = first[-1]
    centre2 = end + (end - np.array([170.0, 480.0])) / 150 * 150
    second = _arc(centre2, 150, 120, 180)
    path = np.vstack((first, second))
    view = view_of(draw(path, 14.0))
    curve, _, why = find_tape(view, TapePrior(), None)
    assert curve is not None, why
    px = view.to_pixels(curve.points_m)
    d = np.min(np.linalg.norm(px[:, None, :] - path[None, :, :], axis=2), axis=1)
    assert np.median(d) < 2.0
    span = px[:, 1].max() - px[:, 1].min()
    assert span > 200                                      # most of the S, not one arc


def test_a_tape_ending_in_view_is_reported_with_its_end():
    path = np.array([[300.0, 600.0], [330.0, 200.0]])     # from below the view to its middle
    view = view_of(draw(path, 18.0))
    curve, _, why = find_tape(view, TapePrior(), None)
    assert curve is not None, why
    assert curve.ends_in_view
    far = view.to_pixels(curve.points_m[-1:])[0]
    assert np.linalg.norm(far - path[1]) < 2 * 18.0
    full = view_of(draw(np.array([[300.0, 600.0], [330.0, -100.0]]), 18.0))
    assert not find_tape(full, TapePrior(), None)[0].ends_in_view


def test_heavy_noise_still_gives_the_tape():
    truth = straight(-12.0, offset=-40)
    view = view_of(draw(truth, 12.0, floor=150, tape=90, noise=20.0, seed=3))
    curve, _, why = find_tape(view, TapePrior(), None)
    assert curve is not None, why
    ang, off = line_errors(curve, view, truth)
    assert ang < 1.0 and off < 1.5


def _textured_floor(seed=5, shape=(480, 640)):
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.normal(0, 1, shape).astype(np.float32), (0, 0), 4.0)
    gradient = np.linspace(0.85, 1.1, shape[1])[None, :]
    img = (150 + 12 * tex / tex.std()) * gradient + rng.normal(0, 3, shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def test_a_floor_without_tape_gives_none_and_a_reason():
    curve, track, why = find_tape(view_of(_textured_floor()), TapePrior(), None)
    assert curve is None and track is None
    assert why.startswith('no tape')


@pytest.mark.parametrize('width_m', [0.012, 0.05])
def test_a_prior_orders_the_search_and_never_gates_it(width_m):
    truth = straight(30.0, offset=25)
    view = view_of(draw(truth, width_m / MPX, seed=7))
    told = find_tape(view, TapePrior(width_m=0.05), None)[0]
    assert told is not None
    assert told.width_m == pytest.approx(width_m, rel=0.15)
    blind = find_tape(view, TapePrior(), None)[0]
    truthful = find_tape(view, TapePrior(width_m=width_m, polarity='dark'), None)[0]
    assert sum(line_errors(truthful, view, truth)) <= sum(line_errors(blind, view, truth)) + 0.2


def test_the_track_is_immutable_learns_the_width_and_follows_the_tape():
    truth = straight(5.0)
    view = view_of(draw(truth, 20.0))
    curve, track, why = find_tape(view, TapePrior(), None)
    assert isinstance(track, Track) and why == 'found'
    with pytest.raises(dataclasses.FrozenInstanceError):
        track.width_m = 1.0
    wrong = dataclasses.replace(track, width_m=0.6 * track.width_m)
    moved = straight(8.0, offset=6.0)
    view2 = view_of(draw(moved, 20.0, seed=1))
    curve2, track2, why2 = find_tape(view2, TapePrior(), wrong)
    assert why2 == 'tracked' and track2.frames == wrong.frames + 1
    assert wrong.width_m < track2.width_m < curve2.width_m * 1.1    # learning the width
    assert wrong.width_m == pytest.approx(0.6 * track.width_m)       # the old state is kept
    ang, off = line_errors(curve2, view2, moved)
    assert ang < 0.5 and off < 1.0


def test_a_lost_tape_is_missed_then_dropped_and_a_moved_one_reacquired():
    view = view_of(draw(straight(0.0), 20.0))
    _, track, _ = find_tape(view, TapePrior(), None)
    empty = view_of(_textured_floor())
    state = track
    for miss in range(1, TUNING.max_misses + 1):
        curve, state, _ = find_tape(empty, TapePrior(), state)
        assert curve is None and state.misses == miss
    assert find_tape(empty, TapePrior(), state)[1] is None
    elsewhere = straight(70.0, offset=-150)                 # far from the tracked tape
    view3 = view_of(draw(elsewhere, 20.0, seed=2))
    curve, track3, why = find_tape(view3, TapePrior(), track)
    assert curve is not None and why == 'found' and track3.frames == 1
    assert line_errors(curve, view3, elsewhere)[0] < 0.5


def test_a_bad_view_gives_a_reason_and_keeps_the_track():
    bad = FloorView(np.zeros((10, 10), np.float32), np.ones((10, 10), bool), MPX, (0.0, 0.0))
    curve, track, why = find_tape(bad, TapePrior(), None)
    assert curve is None and track is None and why.startswith('bad floor view')
