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
A bent tape seen by a forward camera is ranked by its curve, not by its chord.

The view is a tilted camera's rectified floor: a wedge opening away from the robot, the remap's
border repeated beside it, a textured floor with a few straight dark scuffs. Along a bent
tape's chord the first look's profiles miss the tape, so ranked by its line it would not be
among the few candidates that get their robust curve.
"""

import dataclasses

import cv2
import numpy as np
import pytest

from test_tape_far import floor_view as far_bending_view, SHAPE as FAR_SHAPE, MPX as FAR_MPX
from test_tape_far import repeat_border
from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING, find_tape
from visionpf_ros.core.vision.tape.finder import _bent_curve, _follows, _fit
from visionpf_ros.core.vision.tape.ridges import DARK, Ridge

MPX = 0.005                 # [m] per view pixel
SHAPE = (300, 400)
WIDTH_PX = 0.03 / MPX       # a 3 cm tape
SCUFFS = (((60, 40), (110, 60)), ((300, 30), (350, 45)), ((80, 120), (120, 150)),
          ((320, 110), (360, 90)), ((150, 20), (190, 35)), ((250, 70), (290, 60)))
# (length [px], curvature [1/px]) pieces from below the view's near edge, heading forward
SHAPES = {'arc': ((20, 0.0), (300, -1 / 250.0)),
          's-bend': ((20, 0.0), (140, -1 / 180.0), (200, 1 / 180.0))}


def wedge() -> np.ndarray:
    """Return the valid floor of the view: a wedge opening away from the robot."""
    v, u = np.mgrid[0:SHAPE[0], 0:SHAPE[1]]
    return np.abs(u - (SHAPE[1] - 1) / 2) <= 20.0 + 0.62 * (SHAPE[0] - 1 - v)


def centreline(pieces, step: float = 2.0) -> np.ndarray:
    """Return a tape's (u, v) centreline: from below the view, turning piece by piece."""
    pts = [(200.0, SHAPE[0] + 10.0)]
    heading = -np.pi / 2                      # image up is forward
    for length, kappa in pieces:
        for _ in range(int(length / step)):
            heading += kappa * step
            pts.append((pts[-1][0] + step * np.cos(heading), pts[-1][1] + step * np.sin(heading)))
    return np.array(pts)


def paint(floor: np.ndarray, draw, grey: float) -> np.ndarray:
    """Return the floor with what ``draw`` paints on a 4x canvas covered by ``grey``."""
    h, w = floor.shape
    canvas = np.zeros((h * 4, w * 4), np.uint8)
    draw(canvas, int(round(WIDTH_PX * 4)))
    cover = cv2.resize(canvas.astype(np.float32) / 255, (w, h), interpolation=cv2.INTER_AREA)
    return floor + cover * (grey - floor)


def floor_view(line: np.ndarray, seed: int, branch=None) -> FloorView:
    """
    Return the view: a textured light floor, grey scuffs, a dark tape, the border repeated.

    ``branch``: a strip ((u, v), (u, v)) as dark and as wide as the tape, drawn after it.
    """
    rng = np.random.default_rng(seed)
    h, w = SHAPE
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, (h, w)), (0, 0), 3.0)
    floor = 160.0 + 20.0 * texture / texture.std()
    for a, b in SCUFFS:
        floor = paint(floor, lambda c, t, a=a, b=b: cv2.line(
            c, (a[0] * 4, a[1] * 4), (b[0] * 4, b[1] * 4), 255, t), 100.0)
    pts = np.round((line + 0.5) * 4 - 0.5).astype(np.int32)
    floor = paint(floor, lambda c, t: cv2.polylines(c, [pts], False, 255, t, cv2.LINE_8), 50.0)
    if branch is not None:
        a, b = (tuple(int(round(x * 4)) for x in p) for p in branch)
        floor = paint(floor, lambda c, t: cv2.line(c, a, b, 255, t), 50.0)
    image = np.clip(floor + rng.normal(0.0, 3.0, (h, w)), 0, 255).astype(np.uint8)
    valid = wedge()
    repeat_border(image, valid)
    return FloorView(image, valid, MPX, ((h - 1) * MPX + 0.25, (w - 1) / 2 * MPX))


def off_tape_px(view: FloorView, line: np.ndarray, points_m: np.ndarray) -> float:
    """Return the largest distance [px] of found points from the tape's centreline."""
    dense = np.vstack([np.linspace(a, b, 10) for a, b in zip(line[:-1], line[1:])])
    uv = view.to_pixels(points_m)
    return float(np.linalg.norm(uv[:, None] - dense[None], axis=2).min(axis=1).max())


@pytest.mark.parametrize('shape', sorted(SHAPES))
def test_a_bent_tape_is_among_the_refined_when_straight_scuffs_would_fill_them(shape):
    # one refined candidate: ranked by their lines, a straight scuff takes it (or nothing
    # reaches the gate); ranked by its curve, the bent tape does, from the near edge on
    line = centreline(SHAPES[shape])
    whole = {}
    for bent in (False, True):
        tuning = dataclasses.replace(TUNING, refined_candidates=1, rank_bent_by_curve=bent)
        whole[bent] = 0
        for seed in range(3):
            view = floor_view(line, seed)
            tape, _, _ = find_tape(view, TapePrior(), None, tuning)
            if tape is None:
                continue
            uv = view.to_pixels(tape.points_m)
            if bent:
                assert off_tape_px(view, line, tape.points_m) < 0.5 * WIDTH_PX
            if off_tape_px(view, line, tape.points_m) < 0.5 * WIDTH_PX and \
                    uv[0, 1] > SHAPE[0] - 15 and uv[-1, 1] < SHAPE[0] / 2:
                whole[bent] += 1
    assert whole[False] == 0 and whole[True] >= 2


def arc_ridge(kappa: float, length: float, width: float = 6.0) -> Ridge:
    """Return an arc's ridge points (a pixel grid's rounding) from the origin, heading +u."""
    s = np.arange(0.0, length, 1.0)
    pts = np.column_stack((np.sin(kappa * s) / kappa, (1 - np.cos(kappa * s)) / kappa))
    return Ridge(np.rint(pts * 2) / 2, np.ones(len(s)), width, 0, DARK, 'gray')


def follows(ridge: Ridge, **changes) -> bool:
    tuning = dataclasses.replace(TUNING, **changes)
    return _follows(ridge, _fit(ridge.points, ridge.weights, ridge.width_px, tuning), tuning)


def test_an_arcs_ridge_follows_its_curve():
    for kappa in (1 / 60.0, -1 / 120.0, 1 / 250.0):
        assert follows(arc_ridge(kappa, 150.0))


def test_a_corner_of_two_straight_pieces_keeps_its_chord():
    # a tile's corner: two straight arms meeting at 90 (or 60) deg; the curve rounds it
    for turn in (90.0, 60.0):
        a = np.radians(turn)
        arm = np.arange(0.0, 80.0, 1.0)
        pts = np.vstack((np.column_stack((arm - 80.0, np.zeros_like(arm))),
                         np.column_stack((arm * np.cos(a), arm * np.sin(a)))))
        corner = Ridge(np.rint(pts * 2) / 2, np.ones(len(pts)), 6.0, 0, DARK, 'gray')
        assert not follows(corner)
        assert follows(corner, reject_corners=False)      # the flag: the corner passes


def test_a_network_of_lines_keeps_its_chord():
    # grout lines crossing as one component: no curve explains it within a width
    arm = np.arange(-100.0, 100.0, 1.0)
    pts = np.vstack([np.column_stack((arm, np.full_like(arm, y))) for y in (-40.0, 40.0)]
                    + [np.column_stack((np.full_like(arm, x), arm)) for x in (-40.0, 40.0)])
    net = Ridge(pts, np.ones(len(pts)), 6.0, 0, DARK, 'gray')
    assert not follows(net, reject_corners=False)
    assert follows(net, reject_corners=False, bent_max_residual_widths=100.0)


def test_a_bent_piece_starting_inside_a_forward_view_leaves_the_near_part_to_its_search():
    # a tape straight ahead, then a 90 deg turn; its ridge breaks where the turn starts, so
    # the turn is a piece of its own starting inside the view: ranked by its curve it would
    # be reported (the far piece), ranked by its chord the near part's search finds the rest
    view = far_bending_view(seed=4)
    for from_edge, near in ((True, True), (False, False)):
        tuning = dataclasses.replace(TUNING, bent_from_edge=from_edge)
        tape, _, why = find_tape(view, TapePrior(0.05), None, tuning)
        assert tape is not None, why
        nearest_v = view.to_pixels(tape.points_m)[0, 1]
        assert (nearest_v > FAR_SHAPE[0] - 0.1 / FAR_MPX) == near, why


def branched_arc(branch_px: float = 60.0, width: float = 6.0) -> tuple[Ridge, int]:
    """Return an arc's ridge with a straight strip's ridge leaving its middle (one component)."""
    arc = arc_ridge(1 / 120.0, 240.0, width)
    mid = arc.points[len(arc.points) // 2]
    heading = 1.0 + np.pi / 3                           # 60 deg off the arc's tangent there
    s = np.arange(1.0, branch_px, 1.0)
    strip = mid + s[:, None] * np.array([np.cos(heading), np.sin(heading)])
    pts = np.vstack((arc.points, np.rint(strip * 2) / 2))
    return Ridge(pts, np.ones(len(pts)), width, 0, DARK, 'gray'), len(arc.points)


def off_arc_px(curve, ridge: Ridge, arc_points: int) -> float:
    """Return the largest distance [px] of a curve's samples from the arc's ridge points."""
    samples, _ = curve.sample(64)
    arc = ridge.points[:arc_points]
    return float(np.linalg.norm(samples[:, None] - arc[None], axis=2).min(axis=1).max())


def test_a_strip_touching_a_bent_tape_leaves_it_ranked_by_its_own_curve():
    # the strip pulls the curve off the arc: the whole ridge does not follow it, so without
    # the branch rule it keeps its chord; with it, the arc's part is refitted and followed
    ridge, arc_points = branched_arc()
    tuning = dataclasses.replace(TUNING, follow_branches=False)
    assert not _follows(ridge, _fit(ridge.points, ridge.weights, ridge.width_px, tuning),
                        tuning)
    assert _bent_curve(ridge, tuning) is None
    curve = _bent_curve(ridge, TUNING)
    assert curve is not None
    assert off_arc_px(curve, ridge, arc_points) < 0.5 * ridge.width_px
    # an arc without a strip is ranked by its curve as before (the rule is not asked)
    plain = arc_ridge(1 / 120.0, 240.0)
    assert _bent_curve(plain, TUNING) is not None


def test_a_branch_holding_much_of_the_ridge_or_a_network_keeps_its_chord():
    # a strip as long as the tape is not a branch of it, nor is a network of grout lines
    ridge, _ = branched_arc(branch_px=200.0)
    assert _bent_curve(ridge, TUNING) is None
    arm = np.arange(-100.0, 100.0, 1.0)
    pts = np.vstack([np.column_stack((arm, np.full_like(arm, y))) for y in (-40.0, 40.0)]
                    + [np.column_stack((np.full_like(arm, x), arm)) for x in (-40.0, 40.0)])
    assert _bent_curve(Ridge(pts, np.ones(len(pts)), 6.0, 0, DARK, 'gray'), TUNING) is None
