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
The centre correction measured at a tape's edges is not carried past the stations measuring it.

A tape running under a box (or into a shadow, past a strip) shows both its edges at the
stations before it only; the ridge goes on (the box's edge). The correction's cubic, fitted to
a small bow of the measured stations, would bend the end past them by more than half a width.
"""

import dataclasses

import numpy as np

from visionpf_ros.core.vision.tape import TUNING
from visionpf_ros.core.vision.tape.curve import fit_centreline
from visionpf_ros.core.vision.tape.finder import _measured_centres

WIDTH_PX = 8.0
STATIONS = 16
MEASURED = 10           # the near stations see both edges; the far six lie under the box


def straight_ridge_curve():
    """Return a straight ridge's curve along u over 300 px, its stations and normals."""
    s = np.linspace(0.0, 300.0, 150)
    points = np.column_stack((s, 100.0 + np.zeros_like(s)))
    curve = fit_centreline(points, np.ones(len(s)), TUNING.max_degree)
    centres, tangents = curve.sample(STATIONS)
    normals = np.column_stack((-tangents[:, 1], tangents[:, 0]))
    return curve, centres, normals


def corrected_far_end(anchor: bool, seed: int) -> float:
    """Return how far [px] the corrected curve's far end lies from the ridge's straight line."""
    curve, centres, normals = straight_ridge_curve()
    rng = np.random.default_rng(seed)
    ok = np.arange(STATIONS) < MEASURED
    x = np.linspace(-1.0, 1.0, MEASURED)
    offsets = np.zeros(STATIONS)
    # the edges' centre: a bow of a pixel and a half, a few tenths of noise (the edges' step)
    offsets[ok] = 1.5 * (1.0 - x * x) + rng.normal(0.0, 0.3, MEASURED)
    tuning = dataclasses.replace(TUNING, anchor_correction_ends=anchor)
    moved = _measured_centres(centres, offsets, normals, ok, tuning)
    fixed = curve.corrected(moved, TUNING.correction_degree)
    far, _ = fixed.sample(STATIONS)
    return float(np.abs(far[-1, 1] - 100.0))


def test_the_correction_is_not_extrapolated_past_the_stations_measuring_it():
    anchored = [corrected_far_end(True, seed) for seed in range(20)]
    free = [corrected_far_end(False, seed) for seed in range(20)]
    # kept within a quarter width where nothing was measured
    assert max(anchored) < 0.25 * WIDTH_PX
    # the extrapolated cubic of the same measurements bends the end by over half a width
    assert np.median(free) > 0.5 * WIDTH_PX


def test_every_station_measured_is_corrected_as_before():
    curve, centres, normals = straight_ridge_curve()
    offsets = np.linspace(-1.0, 1.0, STATIONS)
    ok = np.ones(STATIONS, bool)
    ok[[4, 9]] = False          # inner gaps (wear) are left out as before: no anchor there
    on = _measured_centres(centres, offsets, normals, ok, TUNING)
    off = _measured_centres(centres, offsets, normals, ok,
                            dataclasses.replace(TUNING, anchor_correction_ends=False))
    np.testing.assert_array_equal(on, off)
    np.testing.assert_allclose(on, (centres + offsets[:, None] * normals)[ok])
