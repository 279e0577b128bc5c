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
The ``wide`` rejector: on a view whose scale a told mount gives, nothing wider than any tape.

A dark band 20 cm wide (a box's shadow, a board) looks like a tape of that width to a finder
that does not know the width. Where the view is metric through the told mount
(``TapePrior.scale_known``), a candidate wider than ``Tuning.max_tape_width_m`` (10 cm) is
floor structure; where the scale is only a height's prior, the rule does not apply.
"""

import dataclasses

import numpy as np

from test_tape_stop import bar, floor
from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING, find_tape
from visionpf_ros.core.vision.tape.finder import all_candidates

MPX = 0.002   # 640 x 480 px: 1.28 x 0.96 m of floor


def view_of(img: np.ndarray) -> FloorView:
    h, w = img.shape
    return FloorView(np.clip(img, 0, 255).astype(np.uint8), np.ones((h, w), bool), MPX,
                     ((h - 1) / 2 * MPX, (w - 1) / 2 * MPX))


def search(img: np.ndarray, scale_known: bool, **tuning):
    prior = TapePrior(None, scale_known=scale_known)
    return find_tape(view_of(img), prior, None, dataclasses.replace(TUNING, **tuning))


def band() -> np.ndarray:
    return bar(floor(3), 80.0, (320, 240), 0.1 / MPX, 70.0)       # 20 cm, dark


def test_a_band_wider_than_any_tape_is_no_tape_where_the_scale_is_known() -> None:
    curve, _, reason = search(band(), scale_known=True)
    assert curve is None, reason
    named = {round(c.width_m, 2): why
             for c, why in all_candidates(view_of(band()), TapePrior(None, scale_known=True))}
    assert any(abs(w - 0.2) < 0.03 and why == 'wide' for w, why in named.items()), named


def test_the_same_band_is_found_where_the_scale_is_a_prior_or_the_rule_off() -> None:
    for scale_known, on in ((False, True), (True, False)):
        curve, _, reason = search(band(), scale_known, reject_wide=on)
        assert curve is not None, reason
        assert abs(curve.width_m - 0.2) < 0.03


def test_a_tape_beside_the_band_is_the_line_where_the_scale_is_known() -> None:
    img = bar(band(), 95.0, (540, 240), 0.025 / MPX, 30.0)          # a 5 cm tape, darker
    curve, _, reason = search(img, scale_known=True)
    assert curve is not None, reason
    assert abs(curve.width_m - 0.05) < 0.01
