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

"""Path geometry (core/path.py): construction, invalid input, nearest point, tape field."""
import math

import numpy as np
import pytest

from visionpf_ros.core.geometry.path import Path


def oval(radius=1.0, straight=2.0, closed=True):
    """Two straights of ``straight`` m and two half circles of ``radius``, counter-clockwise."""
    pts = [(0, 0), (straight + 2 * radius, 0), (straight + 2 * radius, 2 * radius),
           (0, 2 * radius)]
    return Path.from_waypoints(np.array(pts, dtype=float).ravel(), radius, closed)


def test_oval_is_two_straights_and_two_half_circles():
    path = oval()
    kinds = [(round(g.length, 9), g.kappa) for g in path.segments]
    assert kinds == [(2.0, 0.0), (round(math.pi, 9), 1.0), (2.0, 0.0), (round(math.pi, 9), 1.0)]
    assert path.closed
    assert path.length == pytest.approx(4.0 + 2 * math.pi)


def test_a_rectangle_with_small_fillets_keeps_straight_pieces_between_them():
    path = Path.from_waypoints([0, 0, 3, 0, 3, 2, 0, 2], 0.5, closed=True)
    assert [g.kappa for g in path.segments] == [0.0, 2.0] * 4
    assert path.length == pytest.approx(2 * (3 + 2) - 8 * 0.5 + 2 * math.pi * 0.5)


def test_nearest_point_sign_heading_and_arc_length_on_the_oval():
    path = oval()
    p = path.nearest(2.0, -0.3)  # below the first straight: the path is to the left
    assert p.distance == pytest.approx(0.3) and p.s == pytest.approx(1.0)
    assert p.heading == pytest.approx(0.0) and p.kappa == 0.0
    p = path.nearest(2.0, 0.3)   # inside the oval: the path is to the right
    assert p.distance == pytest.approx(-0.3)
    # on the right half circle (centre (3, 1)), 0.2 m outside at its apex
    p = path.nearest(4.2, 1.0)
    assert p.distance == pytest.approx(0.2) and p.kappa == 1.0
    assert p.s == pytest.approx(2.0 + math.pi / 2)
    assert math.cos(p.heading) == pytest.approx(0.0, abs=1e-12) and math.sin(p.heading) > 0
    p = path.nearest(3.5, 1.0)   # inside the bend
    assert p.distance == pytest.approx(-0.5)


def test_clockwise_arc_signs():
    path = Path.arc(0.0, 0.0, 2.0, 0.0, -math.pi)  # starts at (2, 0) heading -y
    p = path.nearest(2.5, 0.0)   # outside a clockwise bend: the path is to the right
    assert p.distance == pytest.approx(-0.5) and p.kappa == -0.5
    assert p.heading == pytest.approx(-math.pi / 2)
    assert path.nearest(1.5, 0.0).distance == pytest.approx(0.5)


def test_open_path_end_is_a_real_end():
    path = Path.from_waypoints([0, 0, 2, 0], 0.0, closed=False)
    p = path.nearest(3.0, 0.1)
    assert p.s == pytest.approx(2.0) and p.beyond_end == pytest.approx(1.0)
    x = np.array([1.0, 1.99, 2.0 + 0.001, 2.3])
    field = path.distance_field(x, np.zeros(4), 0.025)
    assert field[0] == 0.0 and field[1] < 0.025  # inside the tape up to its end
    assert field[2] == pytest.approx(0.026) and field[3] == pytest.approx(0.325)


def test_distance_field_is_the_min_over_segments_where_the_path_approaches_itself():
    # a hairpin: two parallel straights 0.3 m apart joined by a half circle
    path = Path.from_waypoints([0, 0, 2, 0, 2, 0.3, 0, 0.3], 0.15, closed=False)
    field = path.distance_field(np.array([1.0, 1.0]), np.array([0.1, 0.2]), 0.025)
    assert field == pytest.approx([0.1, 0.1])


@pytest.mark.parametrize("kwargs, match", [
    (dict(points=[0, 0], fillet_radius=0.0, closed=False), "at least 2 points"),
    (dict(points=[0, 0, 1, 0, 2], fillet_radius=0.0, closed=False), "x, y pairs"),
    (dict(points=[0, 0, 1, math.nan], fillet_radius=0.0, closed=False), "finite"),
    (dict(points=[0, 0, 1, 0, 1, 1], fillet_radius=2.0, closed=False), "too large"),
    (dict(points=[0, 0, 1, 0, 1, 1], fillet_radius=0.0, closed=False), "corners"),
    (dict(points=[0, 0, 1, 0, 1, 1, 0, 1], fillet_radius=0.6, closed=True), "too large"),
    (dict(points=[0, 0, 1, 0, 1, 0, 2, 1], fillet_radius=0.1, closed=False), "coincide"),
    (dict(points=[0, 0, 1, 0, 0, 0], fillet_radius=0.1, closed=False), "turns back"),
    (dict(points=[0, 0, 1, 0, 1, 1, 0, 1], fillet_radius=-1.0, closed=True), "path_fillet_radius"),
])
def test_invalid_waypoint_paths_are_rejected_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Path.from_waypoints(**kwargs)


@pytest.mark.parametrize("args, match", [
    ((0.0, 0.0, 0.0), "path_circle_radius"),
    ((0.0, math.nan, 1.0), "path_circle_center"),
    ((0.0, 0.0, 1.0, 0.0, 0.0), "path_arc_angle"),
    ((0.0, 0.0, 1.0, 0.0, 7.0), "path_arc_angle"),
])
def test_invalid_arcs_are_rejected_naming_the_field(args, match):
    with pytest.raises(ValueError, match=match):
        Path.arc(*args)


def test_points_wrap_on_a_closed_path():
    path = oval()
    x0, y0 = path.points(np.array([0.5]))
    x1, y1 = path.points(np.array([0.5 + path.length]))
    assert (x0[0], y0[0]) == pytest.approx((x1[0], y1[0]))
    assert (x0[0], y0[0]) == pytest.approx((1.5, 0.0))


def test_a_crossing_is_allowed_and_listed_even_at_the_start():
    # crossed once in the middle of the path; and a figure-eight that starts at its crossing
    # (the crossing falls on a sample of the check: the shifted second pass finds it)
    zigzag = Path.from_waypoints([0, 0, 2, 2, 2, 0, 0, 2], 0.1, closed=False)
    assert len(zigzag.crossings) == 1
    eight = Path.from_waypoints([0, 0, 2, 1.5, 2, -1.5, -2, 1.5, -2, -1.5], 0.5, closed=True)
    (s1, s2), = eight.crossings
    assert min(s1, eight.length - s2) == pytest.approx(0.0, abs=0.05)
    assert abs(s2 - s1) % eight.length > 1.0  # two branches, not neighbours
    assert Path.from_waypoints([0, 0, 4, 0, 4, 2, 0, 2], 1.0, closed=True).crossings == ()


def test_nearest_in_a_window_keeps_the_branch_at_a_crossing():
    eight = Path.from_waypoints([0, 0, 2, 1.5, 2, -1.5, -2, 1.5, -2, -1.5], 0.5, closed=True)
    s_other = next(s for s in eight.crossings[0] if 1.0 < s < eight.length - 1.0)
    x, y = 0.01, -0.02  # next to the crossing at (0, 0)
    first = eight.nearest_in(x, y, -0.3, 0.3)       # the branch heading +36.9 deg
    second = eight.nearest_in(x, y, s_other - 0.3, s_other + 0.3)
    assert math.cos(first.heading - math.atan2(1.5, 2.0)) == pytest.approx(1.0)
    assert math.cos(second.heading - math.atan2(1.5, -2.0)) == pytest.approx(1.0)
    assert abs(second.s - s_other) < 0.3
    # the robot at the crossing heading along the second branch: that one
    aligned = eight.nearest_aligned(0.0, 0.0, math.atan2(1.5, -2.0), 0.02)
    assert abs(aligned.s - s_other) < 0.05


def test_an_open_window_reports_how_far_past_the_end():
    path = Path.from_waypoints([0, 0, 2, 0], 0.0, closed=False)
    p = path.nearest_in(2.5, 0.1, 1.5, 2.5)
    assert p.s == pytest.approx(2.0) and p.beyond_end == pytest.approx(0.5)


def test_per_corner_radii_and_clothoid_transitions():
    square = [0, 0, 4, 0, 4, 4, 0, 4]
    path = Path.from_waypoints(square, [0.5, 1.0, 0.5, 1.0], closed=True)
    radii = sorted({round(1.0 / abs(g.kappa), 9) for g in path.segments if g.kappa})
    assert radii == [0.5, 1.0]
    assert path.length == pytest.approx(16 - 2 * (2 * 0.5 + 2 * 1.0) + math.pi * 1.5)
    eased = Path.from_waypoints([0, 0, 3, 0, 3, 3], 1.0, closed=False, transition=0.5)
    kappas = [g.kappa for g in eased.segments]
    assert kappas[0] == 0.0 and max(kappas) == pytest.approx(1.0)
    # the curvature ramps up in steps (a clothoid), no jump from 0 to 1 / R
    assert 0.0 < kappas[1] < 0.2
    x, y, heading = eased.segments[-1].end
    assert (x, y, heading) == pytest.approx((3.0, 3.0, math.pi / 2))
    with pytest.raises(ValueError, match="path_transition 2 m at point 1 is too long"):
        Path.from_waypoints([0, 0, 9, 0, 9, 9], 1.0, closed=False, transition=2.0)
    with pytest.raises(ValueError, match="one value or one per corner"):
        Path.from_waypoints(square, [0.5, 1.0], closed=True)


def test_pieces_chain_straights_arcs_and_clothoids():
    path = Path.from_pieces(0.0, 0.0, 0.0, [(1.0, 0.0, 0.0), (0.3, 0.0, 2.0),
                                            (math.pi / 4 - 0.3, 2.0, 2.0), (0.3, 2.0, 0.0)])
    x, y, heading = path.segments[-1].end
    # total turn = 0.3 * 2 / 2 * 2 + (pi / 4 - 0.3) * 2 = pi / 2
    assert heading == pytest.approx(math.pi / 2)
    assert path.length == pytest.approx(1.0 + math.pi / 4 + 0.3)


def test_svg_path_data_lines_arcs_and_curves():
    # a stadium drawn in SVG units (y down): counter-clockwise once y is flipped
    track = Path.from_svg("M 0 0 L 1 0 A 0.5 0.5 0 0 0 1 -1 L 0 -1 A 0.5 0.5 0 0 0 0 0 Z")
    assert track.closed and track.length == pytest.approx(2.0 + math.pi)
    assert all(g.kappa >= 0.0 for g in track.segments)
    curve = Path.from_svg("m 0 0 c 1 0 1 1 2 1", scale=0.5)
    x, y, heading = curve.segments[-1].end
    assert (x, y) == pytest.approx((1.0, -0.5), abs=1e-9)
    assert heading == pytest.approx(0.0, abs=0.02)
    corner = Path.from_svg("M 0 0 H 1 V 1")  # a sharp corner is allowed in SVG data
    assert corner.length == pytest.approx(2.0)
    for bad, match in [("", "empty"), ("L 1 1", "start with M"), ("M 0 0 L 1", "needs 2"),
                       ("M 0 0 X 1", "cannot read"), ("M 0 0 L 1 0 M 2 2 L 3 3", "one subpath")]:
        with pytest.raises(ValueError, match=match):
            Path.from_svg(bad)


def test_gaps_leave_the_floor_bare_with_square_ends():
    path = Path.from_waypoints([0, 0, 4, 0], 0.0, closed=False)
    x = np.array([0.5, 1.01, 1.5, 1.99, 2.5])
    field = path.distance_field(x, np.zeros(5), 0.025, gaps=[(1.0, 2.0)])
    assert field[0] == 0.0 and field[4] == 0.0
    assert field[1] == pytest.approx(0.035) and field[2] == pytest.approx(0.525)
    assert field[3] == pytest.approx(0.035)
    ring = Path.arc(0.0, 0.0, 1.0)  # a gap across the start of a closed path
    ends = ring.distance_field(np.array([1.0, 0.0]), np.array([0.0, 1.0]), 0.025,
                               gaps=[(2 * math.pi - 0.1, 0.1)])
    assert ends[0] == pytest.approx(0.125) and ends[1] == pytest.approx(0.0, abs=1e-12)
