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
The ridge stages' fast paths give what the plain ones give.

Both polarities' ridge points in one pass, components labelled on the points' bounding box,
one collinear merge over every level and polarity of a search stage, and the robust fit's
median; and the tracker finds the tape again in the next frame after a small motion.
"""

import numpy as np
import pytest

from visionpf_ros.core.vision.tape import FloorView, TapePrior, find_tape
from visionpf_ros.core.vision.tape.curve import _median, fit_centreline
from visionpf_ros.core.vision.tape.ridges import (DARK, LIGHT, mask_points, merge_collinear,
                                                  Pyramid, Ridge, ridge_components,
                                                  ridge_masks, ridge_points, ridge_response)

NOISE_K, MIN_RESPONSE = 4.0, 2.0
MPX = 0.002


def bars_image(seed=0, shape=(240, 320)):
    """Return a float image with a dark bar, a light bar, a dark diagonal and noise."""
    h, w = shape
    v, u = np.mgrid[0:h, 0:w].astype(float)
    img = np.full(shape, 150.0)
    img -= 90.0 * np.clip(0.5 + 3.0 - np.abs(u - 80.5), 0, 1)          # dark, 6 px
    img += 80.0 * np.clip(0.5 + 2.0 - np.abs(u - 200.5), 0, 1)         # light, 4 px
    img -= 70.0 * np.clip(0.5 + 4.0 - np.abs((u - v) / np.sqrt(2)), 0, 1)  # dark diagonal
    img += np.random.default_rng(seed).normal(0.0, 2.0, shape)
    return img.astype(np.float32)


def test_mask_points_are_nonzero_in_the_same_order():
    rng = np.random.default_rng(1)
    for shape in ((1, 7), (13, 1), (31, 47), (120, 160)):
        mask = rng.random(shape) > 0.8
        vs, us = mask_points(mask)
        ref = np.nonzero(mask)
        assert np.array_equal(vs, ref[0]) and np.array_equal(us, ref[1])
    empty = mask_points(np.zeros((5, 5), bool))
    assert len(empty[0]) == 0 and len(empty[1]) == 0


@pytest.mark.parametrize('level', [0, 1, 2])
def test_both_polarities_in_one_pass_are_each_polarity_alone(level):
    pyr = Pyramid(bars_image())
    resp = ridge_response(pyr[level], level, 1.5)
    both = ridge_masks(resp, (DARK, LIGHT), NOISE_K, MIN_RESPONSE)
    for sign in (DARK, LIGHT):
        alone = ridge_points(resp, sign, NOISE_K, MIN_RESPONSE)
        assert np.array_equal(both[sign], alone)
        assert alone.any()
    assert not (both[DARK] & both[LIGHT]).any()
    # a bar's polarity only: the light bar's centre line is no dark ridge point
    level0 = ridge_masks(ridge_response(pyr[0], 0, 1.5), (DARK, LIGHT), NOISE_K, MIN_RESPONSE)
    assert level0[LIGHT][20:-20, 198:204].any() and not level0[DARK][20:-20, 199:203].any()


def test_a_response_with_nothing_above_the_noise_gives_empty_masks_for_both():
    flat = np.full((60, 80), 100.0, np.float32)
    resp = ridge_response(flat, 0, 1.5)
    masks = ridge_masks(resp, (DARK, LIGHT), NOISE_K, MIN_RESPONSE)
    assert not masks[DARK].any() and not masks[LIGHT].any()
    masks[DARK][5, 5] = True                   # the two masks are separate arrays
    assert not masks[LIGHT].any()
    assert ridge_components(masks[LIGHT], resp, LIGHT, 'gray', 4, 6) == []


def components_by_full_labelling(mask, resp, sign, min_px, keep):
    """Return the components of ``ridge_components`` labelled on the whole level (reference)."""
    import cv2

    count, labels = cv2.connectedComponents(mask.view(np.uint8), connectivity=8)
    vs, us = np.nonzero(mask)
    lab = labels[vs, us]
    mag = resp.strength[vs, us] * sign
    size = np.bincount(lab, minlength=count)
    total = np.bincount(lab, weights=mag, minlength=count)
    total[size < min_px] = 0.0
    total[0] = 0.0
    best = [i for i in np.argsort(total)[::-1][:keep] if total[i] > 0]
    return [np.column_stack((us[lab == i], vs[lab == i])).astype(float) * 2 ** resp.level
            for i in best]


def test_components_on_the_bounding_box_are_those_of_the_whole_level():
    img = bars_image(seed=3)
    for level in (0, 1):
        pyr = Pyramid(img)
        resp = ridge_response(pyr[level], level, 1.5)
        for sign in (DARK, LIGHT):
            mask = ridge_points(resp, sign, NOISE_K, MIN_RESPONSE)
            mask[:, :40] = False             # the box does not start at the level's corner
            found = ridge_components(mask, resp, sign, 'gray', 4, 6)
            ref = components_by_full_labelling(mask, resp, sign, 4, 6)
            assert len(found) == len(ref) > 0
            for ridge, points in zip(found, ref):
                assert np.array_equal(ridge.points, points)
                assert ridge.sign == sign and ridge.level == level


def test_more_components_than_16_bit_labels_stay_apart():
    mask = np.zeros((522, 522), bool)
    mask[1:-1:2, 1:-1:2] = True                 # isolated points: one component each
    resp = ridge_response(np.zeros(mask.shape, np.float32), 0, 1.5)
    ones = np.ones(mask.shape, np.float32)
    resp = type(resp)(0, resp.sigma, ones, resp.half, resp.lxy, 1.0)
    assert mask.sum() > 65535
    found = ridge_components(mask, resp, DARK, 'gray', 1, 3)
    assert len(found) == 3 and all(len(r.points) == 1 for r in found)


def piece(u0, v0, v1, level, sign, width=6.0):
    v = np.arange(v0, v1, dtype=float)
    pts = np.column_stack((np.full(len(v), float(u0)), v))
    return Ridge(pts, np.ones(len(v)), width, level, sign, 'gray')


def test_one_merge_over_levels_and_polarities_joins_only_within_each():
    pieces = [piece(100, 0, 80, 1, DARK), piece(100, 120, 200, 1, DARK),   # one tape, a gap
              piece(100, 0, 80, 1, LIGHT),                             # other polarity
              piece(100, 120, 200, 2, DARK),                           # other level
              piece(300, 0, 80, 2, DARK), piece(300, 100, 200, 2, DARK)]
    joined = merge_collinear(pieces, 8.0, 0.75)
    per_block = []
    for level, sign in ((1, DARK), (1, LIGHT), (2, DARK)):
        block = [p for p in pieces if (p.level, p.sign) == (level, sign)]
        per_block += merge_collinear(block, 8.0, 0.75)
    assert len(joined) == 4
    assert [len(r.points) for r in joined] == [len(r.points) for r in per_block]
    for a, b in zip(joined, per_block):
        assert np.array_equal(a.points, b.points) and (a.level, a.sign) == (b.level, b.sign)


def test_the_fit_median_is_numpys():
    rng = np.random.default_rng(2)
    for n in (1, 2, 3, 10, 11, 48):
        for values in (rng.random(n), rng.integers(0, 3, n).astype(float)):
            assert _median(values) == float(np.median(values))


def test_the_fit_keeps_a_straight_line_straight_and_an_arc_bent():
    s = np.linspace(0.0, 300.0, 200)
    line = np.column_stack((s, 0.25 * s + 4.0))
    assert len(fit_centreline(line, np.ones(len(s)), 4).coeffs) <= 2
    a = np.linspace(0.0, 1.2, 200)
    arc = np.column_stack((250 * np.cos(a), 250 * np.sin(a)))
    fit = fit_centreline(arc, np.ones(len(a)), 4)
    pts, _ = fit.sample(25)
    assert np.abs(np.linalg.norm(pts, axis=1) - 250).max() < 1.0


def test_the_tracker_follows_the_tape_into_the_next_frame():
    h, w = 240, 320
    v, u = np.mgrid[0:h, 0:w].astype(float)
    rng = np.random.default_rng(4)

    def frame(shift):
        img = 170.0 - 120.0 * np.clip(0.5 + 5.0 - np.abs(u - 150.5 - shift - 0.1 * v), 0, 1)
        return np.clip(img + rng.normal(0, 2.0, (h, w)), 0, 255).astype(np.uint8)

    def view(img):
        origin = ((h - 1) / 2 * MPX, (w - 1) / 2 * MPX)
        return FloorView(img, np.ones((h, w), bool), MPX, origin)
    first, track, why = find_tape(view(frame(0.0)), TapePrior(), None)
    assert first is not None and why == 'found'
    second, track2, why2 = find_tape(view(frame(4.0)), TapePrior(), track)
    assert second is not None and why2 == 'tracked'
    assert track2.frames == 2
    # the tracked centreline moved with the tape: 4 px = 8 mm sideways (floor y is -u)
    moved = np.mean(second.points_m[:, 1]) - np.mean(first.points_m[:, 1])
    assert moved == pytest.approx(-4.0 * MPX, abs=0.5 * MPX)
    assert second.width_m == pytest.approx(10.0 * MPX, rel=0.15)
