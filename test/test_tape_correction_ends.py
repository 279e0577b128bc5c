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
The centre correction measured at a tape's edges is carried past its stations only if verified.

A refined candidate's curve is moved onto the centres its stations' edges measure, by a cubic
fitted to those with both edges seen. Past the first and the last of them the cubic is
extrapolated: right where the ridge's curve left the tape (its edges then unseen at its
stations), wrong where the tape ends under a box, in a shadow or past a strip and the ridge
goes on along the other thing (``Tuning.verify_correction_ends``). The views are rendered
floors; the ridge is given, so that its curve is known.
"""

import dataclasses

import cv2
import numpy as np

from visionpf_ros.core.vision.tape import TUNING
from visionpf_ros.core.vision.tape.finder import _Search
from visionpf_ros.core.vision.tape.ridges import DARK, Ridge

SHAPE = (300, 300)
WIDTH_PX = 8.0
END_V = 140.0          # the row where the ridge leaves the tape (or the tape ends)


def view(seed: int, tape_ends: bool) -> np.ndarray:
    """
    Return a light textured floor with a dark tape up the view at u = 150.

    ``tape_ends``: the tape bows by 2 px and ends at ``END_V`` (under a box of the floor's
    colour); else it runs straight to the view's far edge.
    """
    rng = np.random.default_rng(seed)
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, SHAPE), (0, 0), 3.0)
    floor = 170.0 + 8.0 * texture / texture.std()
    v, u = np.mgrid[0:SHAPE[0], 0:SHAPE[1]]
    if tape_ends:
        tape = (np.abs(u - tape_u(v)) <= WIDTH_PX / 2) & (v >= END_V)
    else:
        tape = np.abs(u - 150.0) <= WIDTH_PX / 2
    floor[tape] = 60.0
    return np.clip(floor + rng.normal(0.0, 2.0, SHAPE), 0, 255).astype(np.uint8)


def tape_u(v):
    """Return the ending tape's centre column at rows v: a bow of 2 px."""
    return 150.0 + 2.0 * ((v - 220.0) / 80.0) ** 2


def ridge_u(v, bend: float):
    """Return the ridge's column at rows v: on the tape, then bending away past END_V."""
    return np.where(v >= END_V, 150.0, 150.0 + bend * (END_V - v) ** 2)


def refined_curve(image: np.ndarray, bend: float, verify: bool):
    """Return the refined curve of one given ridge on the view (the finder's scoring)."""
    v = np.arange(SHAPE[0] - 1.0, 20.0, -1.0)
    ridge = Ridge(np.column_stack((ridge_u(v, bend), v)), np.ones(len(v)), WIDTH_PX, 0, DARK,
                  'gray')
    search = _Search(image, np.ones(SHAPE, bool),
                     dataclasses.replace(TUNING, verify_correction_ends=verify))
    points, _ = search._score([ridge], 'gray')[0].curve.sample(16)
    return points


def test_past_a_tapes_end_the_curve_keeps_the_ridge_not_an_extrapolated_correction():
    bend = 0.004      # the ridge past the tape's end: 58 px off its line at the far edge
    far_off, free_far_off = [], []
    for seed in range(5):
        image = view(seed, tape_ends=True)
        for verify, far in ((True, far_off), (False, free_far_off)):
            points = refined_curve(image, bend, verify)
            past = points[points[:, 1] < END_V - 20.0]
            far.append(np.abs(past[:, 0] - ridge_u(past[:, 1], bend)).max())
            if verify:     # the tape itself is corrected as before
                on = points[points[:, 1] > END_V + 10.0]
                assert np.abs(on[:, 0] - tape_u(on[:, 1])).max() < 0.25 * WIDTH_PX
    assert max(far_off) < 0.5 * WIDTH_PX
    # the unverified cubic, fitted to the tape's bow, swings the end past it by widths
    assert np.median(free_far_off) > WIDTH_PX


def test_a_ridge_leaving_a_tape_that_goes_on_is_corrected_onto_the_tape():
    bend = 0.0005     # the ridge leaves the tape by a width at the far edge (7 px)
    for seed in range(5):
        points = refined_curve(view(seed, tape_ends=False), bend, True)
        assert np.abs(points[:, 0] - 150.0).max() < 0.25 * WIDTH_PX
