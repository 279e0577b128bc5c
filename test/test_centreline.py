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

"""A reference point out of view (a forward camera): reached along the tape's near part."""
import math

import numpy as np

from _detector_helpers import circle_tangent
from visionpf_ros.core.geometry.camera import wrap_angle
from visionpf_ros.core.vision.centreline import centreline_features

WIDTH = 0.02      # [m]
MPX = 0.002       # [m] per view pixel
WINDOW = 1.6      # [m] the detector's default window (2 x 0.4 / gamma, gamma 1)


def arc(x0: float, y0: float, heading: float, kappa: float, length: float,
        step: float = 0.01) -> np.ndarray:
    """Return points along a circle of curvature ``kappa`` from a pose (floor metres)."""
    s = np.arange(0.0, length + 1e-9, step)
    if kappa == 0.0:
        return np.column_stack((x0 + s * math.cos(heading), y0 + s * math.sin(heading)))
    phi = heading + kappa * s
    return np.column_stack((x0 + (np.sin(phi) - math.sin(heading)) / kappa,
                            y0 - (np.cos(phi) - math.cos(heading)) / kappa))


def bend_entry(kappa: float, start: float, arc_length: float, straight: float) -> np.ndarray:
    """Return a tape seen from ``start`` m ahead: an arc, then straight on (a bend's exit)."""
    first = arc(start, 0.0, 0.0, kappa, arc_length)
    end = first[-1]
    heading = kappa * arc_length
    return np.vstack((first, arc(*end, heading, 0.0, straight)[1:]))


def test_a_reference_behind_a_bend_is_reached_along_the_near_part_of_the_tape() -> None:
    kappa, start = 1.2, 0.3
    points = bend_entry(kappa, start, 0.5, 0.6)
    rho_true, theta_true = circle_tangent(kappa, start)
    near = centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX, near=True)
    whole = centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX)
    assert abs(math.degrees(wrap_angle(near.theta - theta_true))) < 1.0
    assert abs(near.rho - rho_true) < 0.005
    assert abs(near.kappa - kappa) < 0.1 * kappa
    # one circle over the bend and the straight after it tilts the tangent
    assert abs(math.degrees(wrap_angle(whole.theta - theta_true))) > 5.0


def test_one_circle_that_fits_the_whole_window_is_kept() -> None:
    for kappa in (0.0, 0.8):
        points = arc(0.25, 0.02, 0.1, kappa, 0.9)
        near = centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX, near=True)
        whole = centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX)
        assert (near.rho, near.theta, near.kappa) == (whole.rho, whole.theta, whole.kappa)


def test_a_reference_in_view_is_not_extrapolated() -> None:
    points = bend_entry(1.2, -0.3, 0.5, 0.6)   # the tape passes under the origin
    near = centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX, near=True)
    whole = centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX)
    assert (near.rho, near.theta, near.kappa) == (whole.rho, whole.theta, whole.kappa)


def test_the_tangents_variance_grows_with_the_distance_it_is_carried() -> None:
    rng = np.random.default_rng(3)
    spreads = []
    for start in (0.05, 0.2, 0.5):
        points = arc(start, 0.01, 0.0, 0.0, 0.4) + rng.normal(0.0, 0.0005, (41, 2))
        f = centreline_features(points, 1.0, WIDTH, False, WINDOW, MPX, near=True)
        assert abs(f.theta) < 0.05 and abs(f.rho - 0.01) < 0.01
        # no bend in view: the bend the span cannot show, carried to the reference point
        assert f.covariance[1, 1] >= start ** 2 * f.covariance[2, 2]
        assert f.covariance[0, 0] >= (0.5 * start ** 2) ** 2 * f.covariance[2, 2]
        spreads.append((f.covariance[0, 0], f.covariance[1, 1]))
    rho_var, theta_var = zip(*spreads)
    assert rho_var[0] < rho_var[1] < rho_var[2]
    assert theta_var[0] < theta_var[1] < theta_var[2]
