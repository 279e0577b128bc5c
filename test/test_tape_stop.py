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
The search's stop rule: a stage's sure line ends the search only when it is the whole tape.

``early_accept`` ends the search on a line whose both ends the view explains: at the view's
edge, or a cut end (the bar ends and the floor is there past it). A tape found in part, up to
a crossing tape or a junction, lets the next stages look on; the best line of all wins.
"""

import dataclasses

import numpy as np
import pytest

from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING, find_tape


def floor(seed: int = 0, shape=(480, 640), level: float = 150.0, noise: float = 2.0):
    return np.random.default_rng(seed).normal(level, noise, shape)


def bar(img: np.ndarray, angle_deg: float, centre, half_width: float, value: float,
        extent=None) -> np.ndarray:
    """Paint a bar at ``angle_deg`` (0: image right, 90: image up) through ``centre`` (u, v)."""
    h, w = img.shape
    v, u = np.mgrid[0:h, 0:w].astype(float)
    a = np.radians(angle_deg)
    d = np.array([np.cos(a), -np.sin(a)])
    along = (u - centre[0]) * d[0] + (v - centre[1]) * d[1]
    across = -(u - centre[0]) * d[1] + (v - centre[1]) * d[0]
    mask = np.abs(across) <= half_width
    if extent is not None:
        mask &= (along >= extent[0]) & (along <= extent[1])
    img[mask] = value
    return img


def found(img: np.ndarray, mpx: float, prior: TapePrior, **tuning):
    h, w = img.shape
    view = FloorView(np.clip(img, 0, 255).astype(np.uint8), np.ones((h, w), bool), mpx,
                     ((h - 1) / 2 * mpx, (w - 1) / 2 * mpx))
    curve, _, reason = find_tape(view, prior, None, dataclasses.replace(TUNING, **tuning))
    assert curve is not None, reason
    return curve


def length_m(curve) -> float:
    return float(np.linalg.norm(curve.points_m[-1] - curve.points_m[0]))


def test_the_rule_has_its_flag_off_until_a_refit_needs_it() -> None:
    assert not TUNING.stop_explained


@pytest.mark.parametrize('early_accept', [0.7, 0.5])
def test_a_tape_found_up_to_a_crossing_tape_no_longer_ends_the_search(early_accept) -> None:
    # An 8 px tape at 10 deg crossed by one like it (test_detector_auto's one crossing): the
    # first stage (the prior's scales) finds the tape from the junction to the edge only. A
    # model that scores that half over early_accept (a refit does, 0.87-0.97; here the gate
    # is lowered to make it so with any model) used to end the search on it.
    mpx = 0.00625
    img = floor(5, level=170.0, noise=3.0)
    img = bar(bar(img, 10.0, (319.5, 239.5), 4.0, 60.0), 100.0, (319.5, 239.5), 4.0, 60.0)
    prior = TapePrior(0.05)
    half = found(img, mpx, prior, early_accept=early_accept, stop_explained=False)
    whole = found(img, mpx, prior, early_accept=early_accept, stop_explained=True)
    chord = 640 * mpx / np.cos(np.radians(10.0))
    assert length_m(half) < 0.6 * chord          # stopped on the half
    assert length_m(whole) > 0.8 * chord          # the search went on and found the whole
    for curve in (half, whole):                   # the 10 deg tape (x forward: -80 deg)
        d = curve.points_m[-1] - curve.points_m[0]
        assert abs(abs(np.degrees(np.arctan2(d[1], d[0]))) - 80.0) < 1.0


def test_a_branch_ending_at_another_tape_no_longer_ends_the_search() -> None:
    # A T: a tape of the prior's width runs from the view's edge into a wide tape across the
    # view and stops there. Its inner end is no cut (past it lies the wide tape, no floor).
    mpx = 0.002
    img = bar(bar(floor(), 0.0, (320, 300), 12.0, 60.0), 90.0, (320, 300), 4.0, 60.0,
              (0.0, 400.0))
    prior = TapePrior(8 * mpx, 'dark')
    branch = found(img, mpx, prior, early_accept=0.7, stop_explained=False)
    across = found(img, mpx, prior, early_accept=0.7, stop_explained=True)
    assert abs(branch.width_m - 8 * mpx) < 2 * mpx and length_m(branch) < 0.65
    assert abs(across.width_m - 24 * mpx) < 4 * mpx and length_m(across) > 1.1


@pytest.mark.parametrize('extent', [None, (0.0, 400.0)], ids=['edge_to_edge', 'cut_end'])
def test_a_line_the_view_explains_still_ends_the_search(extent) -> None:
    # A dark tape of the prior's width and polarity, edge to edge or ending on the floor in
    # view (a cut end), and a brighter light bar that a later stage (the other polarity)
    # would score higher: the first stage's sure line ends the search, as before.
    mpx = 0.002
    img = bar(bar(floor(), 90.0, (200, 240), 4.0, 110.0, extent), 90.0, (480, 240), 10.0,
              250.0)
    prior = TapePrior(8 * mpx, 'dark')
    assert found(img, mpx, prior, early_accept=1.01).polarity == 'light'   # no early stop
    stopped = found(img, mpx, prior, stop_explained=True)
    assert stopped.polarity == 'dark' and stopped.confidence >= TUNING.early_accept
    before = found(img, mpx, prior, stop_explained=False)
    assert before.polarity == 'dark' and np.array_equal(before.points_m, stopped.points_m)
