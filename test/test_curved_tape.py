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

"""A curved tape's features when some centre points are off it (not re-measured)."""
import math

import numpy as np

from _detector_helpers import circle_tangent
from visionpf_ros.core.geometry.camera import wrap_angle
from visionpf_ros.core.vision.centreline import centreline_features

WIDTH = 0.05      # [m]
MPX = 0.002       # [m] per view pixel
WINDOW = 0.8      # [m] the detector's default window (2 x 0.4 / gamma, gamma 1)
STATIONS = 16     # the finder's stations along the tape in view


def arc_stations(kappa: float, start: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the finder's stations along an arc from (start, 0) heading 0, and the normals."""
    s = np.linspace(0.0, length, STATIONS)
    phi = kappa * s
    points = np.column_stack((start + np.sin(phi) / kappa, (1.0 - np.cos(phi)) / kappa))
    return points, np.column_stack((-np.sin(phi), np.cos(phi)))


def errors(features, kappa: float, start: float) -> tuple[float, float]:
    """Return the features' (direction error [deg], offset error [m]) at the reference."""
    rho, theta = circle_tangent(kappa, start)
    return (abs(math.degrees(wrap_angle(features.theta - theta))), abs(features.rho - rho))


def test_centre_points_off_a_forward_cameras_arc_do_not_tilt_its_tangent() -> None:
    # an arc seen from 0.15-0.3 m ahead of the reference point (a forward camera): the first
    # two stations kept the finder's low-order curve (a fifth of a width off, either side);
    # carried back over the gap, they would tilt the tangent by 2-4 degrees
    for kappa, start in ((-1.45, 0.15), (-1.23, 0.18), (2.0, 0.3)):
        points, normals = arc_stations(kappa, start, 0.7)
        for first_two in ((-0.29, -0.19), (0.2, 0.12)):
            off = np.zeros(STATIONS)
            off[:2] = np.array(first_two) * WIDTH
            features = centreline_features(points + off[:, None] * normals, 1.0, WIDTH, False,
                                           WINDOW, MPX, near=True)
            angle, offset = errors(features, kappa, start)
            assert angle < 0.5 and offset < 0.002
            assert abs(features.kappa - kappa) < 0.05 * abs(kappa)


def test_centre_points_at_their_precision_all_count() -> None:
    # every station within a fraction of a view pixel of the arc: none is left out, so each
    # one moves the fit (a point left out would not)
    kappa, start = 1.2, 0.3
    points, normals = arc_stations(kappa, start, 0.6)
    rng = np.random.default_rng(3)
    noisy = points + rng.normal(0.0, 0.2 * MPX, STATIONS)[:, None] * normals
    features = centreline_features(noisy, 1.0, WIDTH, False, WINDOW, MPX, near=True)
    angle, offset = errors(features, kappa, start)
    assert angle < 1.0 and offset < 0.005
    for i in (0, STATIONS // 2, STATIONS - 1):
        moved = noisy.copy()
        moved[i] += 0.5 * MPX * normals[i]
        again = centreline_features(moved, 1.0, WIDTH, False, WINDOW, MPX, near=True)
        assert (again.rho, again.theta) != (features.rho, features.theta)


def test_stations_read_across_a_crossing_are_left_out() -> None:
    # one or two stations in the middle of a forward camera's arc a fifth of a width off (read
    # across a crossing tape or a box's edge): the features are those of the arc without them
    for kappa, start in ((-1.45, 0.15), (2.0, 0.3), (0.8, 0.25)):
        points, normals = arc_stations(kappa, start, 0.7)
        for spoilt in ([5], [8], [2, 6]):
            off = np.zeros(STATIONS)
            off[spoilt] = 0.2 * WIDTH
            features = centreline_features(points + off[:, None] * normals, 1.0, WIDTH, False,
                                           WINDOW, MPX, near=True)
            angle, offset = errors(features, kappa, start)
            assert angle < 0.05 and offset < 0.0002


def test_several_stations_off_a_forward_cameras_arc_are_left_out_together() -> None:
    # the first two stations and one or two across a crossing, each a few tenths of a width
    # off: one least-squares circle bends to them all (4-6 deg off), none stands out alone
    kappa, start = -1.45, 0.15
    points, normals = arc_stations(kappa, start, 0.7)
    for spoilt, widths in (([0, 1, 9], [-0.29, -0.19, 0.15]),
                           ([0, 1, 8, 9], [-0.16, -0.1, 0.13, 0.15])):
        off = np.zeros(STATIONS)
        off[spoilt] = np.array(widths) * WIDTH
        features = centreline_features(points + off[:, None] * normals, 1.0, WIDTH, False,
                                       WINDOW, MPX, near=True)
        angle, offset = errors(features, kappa, start)
        assert angle < 0.5 and offset < 0.002
