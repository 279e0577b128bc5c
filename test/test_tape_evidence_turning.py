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
The ``turning`` evidence: a tape's bend is not a wiggle.

A clean bend, however sharp (a straight tape, an arc, a straight tape running into a bend, an
S-bend), turns by nothing beyond the one bend a tape makes in view; a curve that wiggles to
and fro does. Checked on sampled curves and on drawn views of a downward and a tilted camera.
"""

import numpy as np
import pytest

from test_tape_evidence import tilted_view, wedge
from test_tape_finder import _arc, draw, MPX, view_of
from visionpf_ros.core.vision.tape import TapePrior, TUNING
from visionpf_ros.core.vision.tape.evidence import FEATURES, turning
from visionpf_ros.core.vision.tape.finder import all_candidates


def tangents_of(points: np.ndarray, stations: int = 16) -> np.ndarray:
    """Return the unit tangents at ``stations`` points spread evenly along a polyline."""
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(step)))
    at = np.linspace(0.0, s[-1], stations)
    u, v = np.interp(at, s, points[:, 0]), np.interp(at, s, points[:, 1])
    d = np.gradient(np.column_stack((u, v)), axis=0)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def s_bend() -> np.ndarray:
    """Return an S-bend's (u, v) centreline: two arcs turning 60 deg each way."""
    first = _arc(np.array([170.0, 480.0]), 150, 0, -60)
    end = first[-1]
    second = _arc(end + (end - np.array([170.0, 480.0])), 150, 120, 180)
    return np.vstack((first, second))


def arc(radius_m: float) -> np.ndarray:
    """Return an arc entering the view at its bottom and bending right along 520 px."""
    r = radius_m / MPX
    return _arc(np.array([320 + r, 560.0]), r, 180, 180 + np.degrees(520 / r))


def wiggle(amplitude_px: float, waves: float) -> np.ndarray:
    """Return a ridge across the view that wiggles ``waves`` times side to side."""
    v = np.linspace(-20.0, 500.0, 400)
    return np.column_stack((320 + amplitude_px * np.sin(2 * np.pi * waves * v / 480), v))


def into_bend() -> np.ndarray:
    """Return a straight tape running up the view into a quarter turn."""
    up = np.column_stack((np.full(50, 320.0), np.linspace(500.0, 250.0, 50)))
    return np.vstack((up, _arc(np.array([220.0, 250.0]), 100, 0, -90)))


@pytest.mark.parametrize('name', ['straight', 'arc 0.3', 'arc 0.6', 'into bend', 's-bend'])
def test_a_clean_bend_turns_by_nothing_beyond_its_one_bend(name):
    points = {'straight': np.array([[320.0, 500.0], [300.0, -20.0]]), 'arc 0.3': arc(0.3),
              'arc 0.6': arc(0.6), 'into bend': into_bend(), 's-bend': s_bend()}[name]
    points = points if len(points) > 2 else np.linspace(points[0], points[1], 50)
    tangents = tangents_of(points)
    total = np.abs(np.diff(np.unwrap(np.arctan2(tangents[:, 1], tangents[:, 0])))).sum()
    assert turning(tangents[None])[0] < 0.01
    if name != 'straight':      # the bend itself turns a lot: that is not what is counted
        assert total > 0.8


@pytest.mark.parametrize('amplitude, waves', [(6.0, 1.5), (12.0, 2.5), (20.0, 3.0)])
def test_a_wiggle_turns_beyond_one_bend(amplitude, waves):
    assert turning(tangents_of(wiggle(amplitude, waves))[None])[0] > 0.3


def following(view, path: np.ndarray, within_px: float = 2.0) -> list[float]:
    """
    Return the ``turning`` of every candidate of every stage that follows the drawn path.

    A candidate follows it when half its points lie within ``within_px`` of the path; every
    candidate is looked at (not only the one reported, which the model in use chooses).
    """
    dense = np.vstack([np.linspace(a, b, 20) for a, b in zip(path[:-1], path[1:])])
    out = []
    for curve, rejected in all_candidates(view, TapePrior(0.05), TUNING):
        uv = view.to_pixels(curve.points_m)
        if np.median(np.linalg.norm(uv[:, None] - dense[None], axis=2).min(axis=1)) < within_px:
            out.append(float(curve.evidence[FEATURES.index('turning')]))
    return out


# the tight arc leaves a tilted camera's wedge of floor within a few widths: downward only
@pytest.mark.parametrize('camera, name', [('downward', 'arc 0.3'), ('downward', 'arc 0.6'),
                                          ('downward', 's-bend'), ('tilted', 'arc 0.6'),
                                          ('tilted', 's-bend')])
def test_a_drawn_bend_found_by_the_finder_scores_no_wiggle(camera, name):
    points, width = {'arc 0.3': (arc(0.3), 20.0), 'arc 0.6': (arc(0.6), 20.0),
                     's-bend': (s_bend(), 14.0)}[name]
    image = draw(points, width)
    view = view_of(image) if camera == 'downward' else tilted_view(image.astype(float), wedge())
    turns = following(view, points)
    assert turns and max(turns) < 0.05


@pytest.mark.parametrize('camera', ['downward', 'tilted'])
@pytest.mark.parametrize('amplitude, waves', [(6.0, 1.5), (10.0, 1.5)])
def test_a_drawn_wiggling_ridge_found_by_the_finder_scores_its_wiggle(camera, amplitude, waves):
    path = wiggle(amplitude, waves)
    image = draw(path, 14.0, tape=120.0)
    view = view_of(image) if camera == 'downward' else tilted_view(image.astype(float), wedge())
    turns = following(view, path)
    assert turns and max(turns) > 0.1        # the curve that follows the wiggle counts it
