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
A short bent span seen far ahead of the reference point keeps its bend.

A forward camera sees 24 cm of a 5 cm tape on a gentle arc, starting 17 cm ahead of the robot's
centre: the bend cuts the squared residual by a few view pixels squared only, less than the
3-sigma test a reference point in view uses. Carried straight back over the gap, the refused
bend tilts the tangent by kappa times the gap (about 6 deg); the bend kept, by its own error.
"""

import math
import sys

import numpy as np
import pytest

from _detector_helpers import angle_error, circle_tangent
from test_centreline import arc
import visionpf_ros.core.vision.centreline as centreline

WIDTH = 0.05       # [m]
MPX = 0.0009       # [m] per view pixel
WINDOW = 0.8       # [m]
START = 0.17       # [m] the tape's first seen point ahead of the reference point
SPAN = 0.24        # [m] of tape in view
STATIONS = 16      # the finder's centre points along a tape
NOISE_PX = 0.2     # the centres' lateral error [view px]


def seen(kappa: float, seed: int) -> np.ndarray:
    """Return the finder's centre points of an arc from START ahead, with lateral noise."""
    points = arc(START, 0.0, 0.0, kappa, SPAN, SPAN / (STATIONS - 1))
    heading = kappa * np.linspace(0.0, SPAN, len(points))
    normal = np.column_stack((-np.sin(heading), np.cos(heading)))
    noise = np.random.default_rng(seed).normal(0.0, NOISE_PX * MPX, len(points))
    return points + noise[:, None] * normal


def tangent_error_deg(kappa: float, seed: int) -> float:
    """Return the error [deg] of the features' tangent at the reference point."""
    f = centreline.centreline_features(seen(kappa, seed), 1.0, WIDTH, False, WINDOW, MPX,
                                       True, 0.0, True)
    theta = circle_tangent(kappa, START)[1] if kappa else 0.0
    return math.degrees(angle_error(f.theta, theta))


@pytest.mark.parametrize('kappa', (0.35, -0.4))
def test_a_short_bend_far_ahead_is_carried_back_along_its_circle(kappa, monkeypatch):
    errors = [tangent_error_deg(kappa, seed) for seed in range(5)]
    assert max(errors) < 1.0
    # the in-view test refuses the bend: the straight line carried over the gap is degrees off
    monkeypatch.setattr(centreline, 'BEND_SIGNIFICANCE_BEHIND', centreline.BEND_SIGNIFICANCE)
    assert min(tangent_error_deg(kappa, seed) for seed in range(5)) > 5.0


def test_a_straight_tape_far_ahead_stays_straight_within_its_noise():
    assert max(tangent_error_deg(0.0, seed) for seed in range(5)) < 1.0


def test_a_bend_under_the_reference_point_keeps_the_three_sigma_test():
    # the same short span passing under the origin: no gap, the in-view test decides
    points = arc(-0.5 * SPAN, 0.0, 0.0, 0.3, SPAN, SPAN / (STATIONS - 1))
    f = centreline.centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX, True, 0.0, True)
    assert f.kappa == 0.0


def test_a_scattered_straight_tape_far_ahead_is_not_bent_by_its_scatter(monkeypatch):
    # centres scattered by 1.5 view px: the bend's test counts that scatter, not the 1 px
    # precision (against the precision alone, a third more spurious bends: mean 1.3 deg)
    monkeypatch.setattr(sys.modules[__name__], 'NOISE_PX', 1.5)
    errors = [tangent_error_deg(0.0, seed) for seed in range(40)]
    assert np.mean(errors) < 1.0
