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
The covariance of (rho, theta) at a reference point behind the tape (a forward camera).

Three terms beyond the fit's own: the curvature may change over the unseen gap
(``UNSEEN_CURVATURE_CHANGE``), a straight line carried over it keeps the bend its span can
show, and the other model (the curvature changing in view, two arcs joined) widens it by its
weight. A reference point in view keeps the fit's covariance exactly.
"""
import math

import numpy as np

from _detector_helpers import angle_error, circle_tangent
from test_centreline import arc
import visionpf_ros.core.vision.centreline as centreline

WIDTH = 0.02       # [m]
MPX = 0.0009       # [m] per view pixel
WINDOW = 1.6       # [m]
START = 0.2        # [m] the tape's first seen point ahead of the reference point
SPAN = 0.3         # [m] of tape in view
STATIONS = 16      # the finder's centre points along a tape
NOISE_PX = 0.3     # the centres' lateral error [view px]


def features(points: np.ndarray) -> centreline.CurveFeatures:
    """Return the curve features of a forward camera's centre points (near part first)."""
    return centreline.centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX, True, 0.0,
                                          True)


def straight_seen(rng: np.random.Generator) -> np.ndarray:
    """Return a straight tape's centre points from START ahead, with lateral noise."""
    seen = arc(START, 0.0, 0.0, 0.0, SPAN, SPAN / (STATIONS - 1))
    return seen + rng.normal(0.0, NOISE_PX * MPX, seen.shape) * np.array([0.0, 1.0])


def changed_tangent(rng: np.random.Generator, change: float) -> float:
    """
    Return the true theta at the reference of a tape straight in view, bent over the gap.

    The curvature changes by a normal ``change`` (one sigma) at a point uniform over the gap:
    the model of ``centreline._unseen_change``.
    """
    bend_at = rng.uniform(0.0, START)
    kappa = rng.normal(0.0, change)
    straight = arc(START, 0.0, math.pi, 0.0, bend_at, 0.001)   # travelled backwards
    unseen = np.vstack((straight, arc(*straight[-1], math.pi, -kappa, 0.6, 0.001)[1:]))
    i = int(np.argmin(np.hypot(*unseen.T)))
    forward = unseen[i - 1] - unseen[i + 1]
    return math.atan2(forward[1], forward[0])


def coverage(change: float, trials: int = 100) -> float:
    """Return the share of theta errors within 2 reported sigmas over random unseen bends."""
    rng = np.random.default_rng(1)
    inside = 0
    for _ in range(trials):
        theta = changed_tangent(rng, change)
        f = features(straight_seen(rng))
        inside += angle_error(f.theta, theta) <= 2.0 * math.sqrt(f.covariance[1, 1])
    return inside / trials


def test_an_unseen_change_of_curvature_is_covered_as_modelled(monkeypatch):
    # the tape bends over the gap as the model says: about 95 % within 2 sigma
    assert 0.9 <= coverage(centreline.UNSEEN_CURVATURE_CHANGE) <= 0.99
    # without the term the straight line's own covariance is overconfident
    monkeypatch.setattr(centreline, 'UNSEEN_CURVATURE_CHANGE', 0.0)
    assert coverage(0.25) < 0.85


def test_the_unseen_change_grows_with_the_gap_as_derived():
    for gap in (0.1, 0.3):
        block = centreline._unseen_change(gap)
        change2 = centreline.UNSEEN_CURVATURE_CHANGE ** 2
        assert math.isclose(block[1, 1], change2 * gap ** 2 / 3.0)     # tangent: change l
        assert math.isclose(block[0, 0], change2 * gap ** 4 / 20.0)    # offset: change l^2 / 2
        assert block[0, 1] == block[1, 0] < 0.0    # carried backwards: opposite signs


def test_a_reference_in_view_keeps_the_fits_covariance(monkeypatch):
    points = arc(-0.5 * SPAN, 0.01, 0.0, 0.8, SPAN, SPAN / (STATIONS - 1))   # under the origin
    before = features(points)
    monkeypatch.setattr(centreline, 'UNSEEN_CURVATURE_CHANGE', 10.0)
    after = features(points)
    plain = centreline.centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX)
    assert np.array_equal(before.covariance, after.covariance)
    assert np.array_equal(before.covariance, plain.covariance)


def test_a_straight_tape_far_ahead_has_a_sigma_of_its_bend_not_of_half_a_turn():
    rng = np.random.default_rng(2)
    sigmas, errors = [], []
    for _ in range(20):
        f = features(straight_seen(rng))
        sigmas.append(math.degrees(math.sqrt(f.covariance[1, 1])))
        errors.append(math.degrees(angle_error(f.theta, 0.0)))
    # half a turn over the span carried over the gap would be 60 deg
    assert np.median(sigmas) < 5.0
    assert np.mean(np.array(errors) <= 2.0 * np.array(sigmas)) >= 0.9


def s_bend(near_kappa: float, near_length: float, far_kappa: float, far_length: float,
           seed: int, noise_px: float = NOISE_PX) -> np.ndarray:
    """Return the centre points of an S-bend whose inflection is in view, from START ahead."""
    step = (near_length + far_length) / (STATIONS - 1)
    near = arc(START, 0.0, 0.0, near_kappa, near_length, step / 4)
    far = arc(*near[-1], near_kappa * near_length, far_kappa, far_length, step / 4)
    dense = np.vstack((near, far[1:]))
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))))
    points = dense[np.searchsorted(s, np.linspace(0.0, s[-1] - 1e-9, STATIONS))]
    heading = np.gradient(points, axis=0)
    normal = np.column_stack((-heading[:, 1], heading[:, 0])) / np.hypot(*heading.T)[:, None]
    noise = np.random.default_rng(seed).normal(0.0, noise_px * MPX, STATIONS)
    return points + noise[:, None] * normal


def test_an_inflection_in_view_widens_the_tangents_covariance(monkeypatch):
    # 10 cm of a 0.67 m arc, then the other way: one circle fits the far arc, tens of degrees
    # off at the reference point; the joined arcs' tangent says how far
    theta = circle_tangent(1.5, START)[1]
    cases = [features(s_bend(1.5, 0.1, -1.5, 0.3, seed)) for seed in range(5)]
    assert min(angle_error(f.theta, theta) for f in cases) > math.radians(20.0)
    assert all(angle_error(f.theta, theta) <= 2.0 * math.sqrt(f.covariance[1, 1])
               for f in cases)
    # the one circle's own covariance does not
    monkeypatch.setattr(centreline, '_spread', lambda chosen, *_: chosen)
    narrow = [features(s_bend(1.5, 0.1, -1.5, 0.3, seed)) for seed in range(5)]
    assert all(angle_error(f.theta, theta) > 2.0 * math.sqrt(f.covariance[1, 1])
               for f in narrow)


def test_the_joined_arcs_fit_a_drawn_s_bend():
    # the other model on a 12 cm arc of curvature -1.2, then +1.2: from one circle's fit, the
    # near arc's curvature and tangent at the reference point come out, the far arc's too
    points = s_bend(-1.2, 0.12, 1.2, 0.4, 0, noise_px=0.0)
    one, _ = centreline._fit_circle(points, np.array([0.0, 0.0, 0.0]), 3, 10.0)
    fit, _, resid = centreline._joined(points, one, 10.0, WIDTH)
    assert np.max(np.abs(resid)) < 0.5 * MPX
    # the true join falls between two centre points (2 cm apart): the near arc is 40 % off
    assert -1.8 < fit[2] < -0.9 and abs(fit[3] - 1.2) < 0.1
    assert angle_error(fit[1], circle_tangent(-1.2, START)[1]) < math.radians(8.0)
    assert angle_error(one[1], circle_tangent(-1.2, START)[1]) > math.radians(30.0)


def seen_from(gap: float, kappa: float, span: float, rng: np.random.Generator) -> np.ndarray:
    """Return STATIONS noisy centre points of an arc from the origin, seen from ``gap`` on."""
    dense = arc(0.0, 0.0, 0.0, kappa, gap + span, 0.0005)
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))))
    points = dense[s >= gap]
    points = points[np.linspace(0, len(points) - 1, STATIONS).astype(int)]
    return points + rng.normal(0.0, NOISE_PX * MPX, points.shape) * np.array([0.0, 1.0])


def test_a_short_piece_far_ahead_has_the_sigma_of_the_bend_it_shows_not_of_half_a_turn():
    # 3 tape widths seen 10 widths ahead (a tape's end in view, a corner): too short to
    # resolve a bend, so it is fitted straight; half a turn over its span carried over the gap
    # would be 300 deg, the bend its points can show some tens
    rng = np.random.default_rng(3)
    for kappa in (0.0, 1.0, 2.0):    # the true tape straight, or bent to a 1 m or 0.5 m radius
        fits = [features(seen_from(START, kappa, 3.0 * WIDTH, rng)) for _ in range(20)]
        sigmas = np.array([math.sqrt(f.covariance[1, 1]) for f in fits])
        errors = np.array([angle_error(f.theta, 0.0) for f in fits])
        assert all(f.kappa == 0.0 for f in fits)
        assert np.degrees(np.median(sigmas)) < 60.0, kappa
        assert np.mean(errors <= 2.0 * sigmas) >= 0.9, kappa


def test_a_line_carries_its_bend_from_its_points_centroid_not_from_the_tapes_first_point():
    # a line fitted to 0.3 m of an arc 5 cm ahead is its tangent near the middle of the
    # points: the bend's tangent error at the reference grows over 0.2 m, not over the gap
    rng = np.random.default_rng(4)
    for kappa in (0.5, 1.0, 2.0):
        fits = [centreline.centreline_features(seen_from(0.05, kappa, 0.3, rng), 1.0, WIDTH,
                                               False, WINDOW, MPX, False) for _ in range(20)]
        sigmas = np.array([math.sqrt(f.covariance[1, 1]) for f in fits])
        errors = np.array([angle_error(f.theta, 0.0) for f in fits])
        assert np.mean(errors <= 2.0 * sigmas) >= 0.95, kappa
        assert np.median(errors) > math.radians(5.0) * kappa     # (the line is off: a bend)
