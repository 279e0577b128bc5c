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
A tape that bends far ahead in a view reaching far (a low forward camera, no max_lookahead).

The view is a forward camera's rectified floor: a wedge, narrow near the robot (the bottom
rows), wide far ahead, the remap's border repeated beside it. The tape runs straight ahead
from the bottom for 0.37 m, then turns left by 90 deg on a 0.6 m radius and leaves the wedge:
one low-order curve does not follow it, so the whole view's evidence is poor; its near part
is the tape.
"""

import dataclasses

import cv2
import numpy as np
import pytest

from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING, find_tape

MPX = 0.007
SHAPE = (356, 434)
STRAIGHT_U = 212.0
BEND_V = 303.0
RADIUS_PX = 0.6 / MPX
TEXTURE_PX = 3.5      # the floor's texture: 2.5 cm blobs of 25 grey levels (the S-curve world's)
TEXTURE_GREY = 25.0


def wedge() -> np.ndarray:
    """Return the valid floor of the view: a wedge opening away from the robot."""
    v, u = np.mgrid[0:SHAPE[0], 0:SHAPE[1]]
    return np.abs(u - 217.0) <= 25.0 + 0.6 * (SHAPE[0] - 1 - v)


def repeat_border(image: np.ndarray, valid: np.ndarray) -> None:
    """Fill each row beside the valid floor with its border pixel, as the view's remap does."""
    for v in range(image.shape[0]):
        cols = np.flatnonzero(valid[v])
        image[v, :cols[0]], image[v, cols[-1] + 1:] = image[v, cols[0]], image[v, cols[-1]]


def centreline() -> np.ndarray:
    """Return the tape's (u, v) centreline: straight up from the bottom, then a left turn."""
    up = np.column_stack((np.full(20, STRAIGHT_U), np.linspace(SHAPE[0] + 5, BEND_V, 20)))
    a = np.linspace(0.0, np.pi / 2, 60)
    arc = np.column_stack((STRAIGHT_U - RADIUS_PX + RADIUS_PX * np.cos(a),
                           BEND_V - RADIUS_PX * np.sin(a)))
    left = np.column_stack((np.linspace(arc[-1, 0], -20.0, 20), np.full(20, arc[-1, 1])))
    return np.vstack((up, arc, left))


def floor_view(tape: bool = True, seed: int = 0) -> FloorView:
    """Return the view: a textured light floor, a dark 5 cm tape, the border repeated."""
    rng = np.random.default_rng(seed)
    h, w = SHAPE
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, (h, w)), (0, 0), TEXTURE_PX)
    floor = 170.0 + TEXTURE_GREY * texture / texture.std()
    if tape:
        canvas = np.zeros((h * 4, w * 4), np.uint8)
        pts = np.round((centreline() + 0.5) * 4 - 0.5).astype(np.int32)
        cv2.polylines(canvas, [pts], False, 255, int(round(0.05 / MPX * 4)), cv2.LINE_8)
        cover = cv2.resize(canvas.astype(np.float32) / 255, (w, h), interpolation=cv2.INTER_AREA)
        floor = floor + cover * (40.0 - floor)
    image = np.clip(floor + rng.normal(0.0, 3.0, (h, w)), 0, 255).astype(np.uint8)
    valid = wedge()
    repeat_border(image, valid)
    return FloorView(image, valid, MPX, ((h - 1) * MPX + 0.3, (w - 1) / 2 * MPX))


def tape_error_m(view: FloorView, points_m: np.ndarray) -> float:
    """Return the largest distance [m] of the points from the tape's centreline."""
    line = centreline()
    dense = np.vstack([np.linspace(a, b, 50) for a, b in zip(line[:-1], line[1:])])
    uv = view.to_pixels(points_m)
    return float(np.linalg.norm(uv[:, None] - dense[None], axis=2).min(axis=1).max() * MPX)


def assert_near_part(view: FloorView, points_m: np.ndarray) -> None:
    """Assert the points are the tape from the view's near edge to about where it bends."""
    assert tape_error_m(view, points_m) < 0.01
    uv = view.to_pixels(points_m)
    assert uv[0, 1] > SHAPE[0] - 0.1 / MPX           # from the near edge, along travel
    assert uv[0, 1] - uv[-1, 1] > 0.2 / MPX          # no stub
    assert uv[-1, 1] > BEND_V - 0.2 / MPX            # not far into the turn


def test_the_near_part_of_a_tape_bending_far_ahead_is_found():
    found = 0
    for seed in range(8):
        view = floor_view(seed=seed)
        tape, _, _ = find_tape(view, TapePrior(0.05), None)
        if tape is None:
            continue
        found += 1
        assert tape.confidence >= TUNING.accept
        # the straight ahead, up to about where it bends: what one circle follows
        assert_near_part(view, tape.points_m)
        assert not tape.ends_in_view                 # the tape goes on
    assert found >= 7                                # of 8 noise and texture draws


def test_without_the_near_part_the_bending_tape_is_not_found():
    """The finding this answers: over the whole view its evidence is too poor."""
    view = floor_view()
    tape, _, why = find_tape(view, TapePrior(0.05), None,
                             dataclasses.replace(TUNING, near_retry=False))
    assert tape is None and why.startswith('no tape')


def test_the_tracked_tape_stays_its_near_part():
    view = floor_view(seed=0)
    _, track, _ = find_tape(view, TapePrior(0.05), None)
    assert track is not None and track.near
    tape, track, why = find_tape(floor_view(seed=5), TapePrior(0.05), track)
    assert tape is not None, why
    assert_near_part(view, tape.points_m)


@pytest.mark.parametrize('seed', range(8))
def test_the_near_part_finds_no_tape_on_a_bare_floor(seed):
    tape, _, why = find_tape(floor_view(tape=False, seed=seed), TapePrior(0.05), None)
    assert tape is None, why
