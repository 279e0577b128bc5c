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
The vectorised path queries give the answers of the scalar per-segment ones.

The reference below is the per-segment code the vectorised ``Path`` replaced: a loop over
``Segment.project`` (kept unchanged) for the tape's distance field and the nearest point,
on random points around paths of every segment kind: straights, arcs turning either way,
full circles, clothoids (stepped arcs), open ends, gaps, a closed path's wrap.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim_node.render import FloorAppearance, FloorRenderer
from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, GroundLine
from visionpf_ros.core.geometry.path import Path

HALF = 0.025
EXACT = 1e-9  # [m]


def reference_segment(path: Path, i: int, px, py, half: float, intervals=()) -> np.ndarray:
    """Segment i's part of the distance field, per segment as before the vectorisation."""
    g = path.segments[i]
    signed, _, along = g.project(px, py)
    d = np.abs(signed)
    if not path.closed and i == 0:
        d = np.maximum(d, half - along)
    if not path.closed and i == len(path.segments) - 1:
        d = np.maximum(d, half + along - g.length)
    start, end = path.starts[i], path.starts[i + 1]
    for a, b in intervals:
        if b < start - 4.0 * half or a > end + 4.0 * half:
            continue
        s = start + along
        inside = (s > a) & (s < b)
        d = np.where(inside, np.maximum(d, half + np.minimum(s - a, b - s)), d)
    return d


def reference_field(path: Path, px, py, half: float, view=None, gaps=()) -> np.ndarray:
    best = np.full(np.shape(px), 1e6)
    intervals = path.gap_intervals(gaps)
    for i in range(len(path.segments)):
        if view is not None:
            bx, by, br = path.bounding_circle(i)
            if math.hypot(bx - view[0], by - view[1]) > br + view[2] + 4.0 * half:
                continue
        np.minimum(best, reference_segment(path, i, px, py, half, intervals), out=best)
    return best


def reference_nearest(path: Path, x: float, y: float) -> tuple[int, float, float, float]:
    """(segment, signed distance, s on it, beyond an end) of the first of the nearest."""
    best = None
    last = len(path.segments) - 1
    for i, g in enumerate(path.segments):
        signed, s, along = (float(v[0]) for v in g.project(np.array([x]), np.array([y])))
        beyond = 0.0
        if not path.closed and i == 0 and along < 0.0:
            beyond = -along
        if not path.closed and i == last and along > g.length:
            beyond = along - g.length
        if best is None or abs(signed) < abs(best[1]) - 1e-12:
            best = (i, signed, s, beyond)
    return best


PATHS = {
    "tight_loop": Path.from_waypoints([[-1.5, -0.75], [1.5, -0.75], [1.5, 0.75], [-1.5, 0.75]],
                                      0.4, True, 0.15),
    "open_clothoids": Path.from_waypoints([[0, 0], [2, 0], [2, 1], [3, 2]], 0.3, False, 0.1),
    "cw_arc": Path.arc(0.5, 0.5, 1.0, 0.5, -3.0),
    "ccw_circle": Path.arc(0.0, 0.0, 0.8, 0.0, 2.0 * math.pi),
    "pieces": Path.from_pieces(-1.0, 0.0, 0.3, [(1.0, 0.0, 0.0), (0.6, 0.0, 2.0),
                                                (0.5, 2.0, 2.0), (0.6, 2.0, -1.5),
                                                (0.8, -1.5, -1.5)]),
    "line": Path.from_pieces(-1.0, -0.5, 0.4, [(2.5, 0.0, 0.0)]),
}


def random_points(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-2.5, 3.5, n), rng.uniform(-2.0, 2.5, n)


@pytest.mark.parametrize("name", PATHS)
def test_distance_field_and_segments_match_the_scalar_functions(name):
    path = PATHS[name]
    px, py = random_points(6000, 1)
    # points on and just off the tape too, where the min and the edges matter
    s = np.linspace(0.0, path.length, 2000)
    qx, qy = path.points(s)
    rng = np.random.default_rng(2)
    px = np.concatenate((px, qx + rng.normal(0.0, 0.03, s.size)))
    py = np.concatenate((py, qy + rng.normal(0.0, 0.03, s.size)))
    gaps = [(0.3 * path.length, 0.3 * path.length + 0.2), (path.length - 0.1, path.length + 0.2)]
    for g in ((), gaps):
        want = reference_field(path, px, py, HALF, gaps=g)
        np.testing.assert_allclose(path.distance_field(px, py, HALF, gaps=g), want,
                                   rtol=0.0, atol=EXACT)
        view = (0.3, 0.2, 1.2)
        np.testing.assert_allclose(path.distance_field(px, py, HALF, view, g),
                                   reference_field(path, px, py, HALF, view, g),
                                   rtol=0.0, atol=EXACT)
        below = 0.06
        got = path.distance_field(px, py, HALF, gaps=g, below=below)
        under = want < below
        assert under.sum() > 500  # the check sees the tape
        np.testing.assert_allclose(got[under], want[under], rtol=0.0, atol=EXACT)
        assert np.all(got[~under] >= below - EXACT)
        intervals = path.gap_intervals(g)
        for i in range(len(path.segments)):
            np.testing.assert_allclose(path.segment_distance(i, px, py, HALF, intervals),
                                       reference_segment(path, i, px, py, HALF, intervals),
                                       rtol=0.0, atol=EXACT)


@pytest.mark.parametrize("name", PATHS)
def test_nearest_point_matches_the_scalar_loop(name):
    path = PATHS[name]
    px, py = random_points(300, 3)
    for x, y in zip(px.tolist(), py.tolist()):
        i, signed, s, beyond = reference_nearest(path, x, y)
        p = path.nearest(x, y)
        assert p.distance == pytest.approx(signed, abs=EXACT)
        assert p.s == pytest.approx(path.starts[i] + s, abs=EXACT)
        assert p.beyond_end == pytest.approx(beyond, abs=EXACT)
        assert p.kappa == path.segments[i].kappa


def test_block_field_is_exact_where_a_block_can_hold_the_tape():
    path = PATHS["open_clothoids"]
    rng = np.random.default_rng(4)
    lx = rng.uniform(-0.02, 0.02, (800, 16)) + rng.uniform(-1.5, 1.5, (800, 1))
    ly = rng.uniform(-0.02, 0.02, (800, 16)) + rng.uniform(-1.2, 1.2, (800, 1))
    cx, cy = lx.mean(axis=1), ly.mean(axis=1)
    radius = np.max(np.hypot(lx - cx[:, None], ly - cy[:, None]), axis=1)
    pose = (1.2, 0.6, 0.7)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    wx, wy = pose[0] + c * lx - s * ly, pose[1] + s * lx + c * ly
    gaps = [(1.0, 1.3)]
    want = reference_field(path, wx, wy, HALF, gaps=gaps)
    got = path.block_distance_field(lx, ly, (cx, cy, radius), pose, HALF, 0.05, gaps)
    under = want < 0.05
    assert under.sum() > 200
    np.testing.assert_allclose(got[under], want[under], rtol=0.0, atol=EXACT)
    assert np.all(got[~under] >= 0.05 - EXACT)


class ReferenceRenderer(FloorRenderer):
    """The renderer with the tape's distance of every pixel from the scalar reference."""

    def tape_distance_to_path(self, x, y, yaw, path=None, width=None, gaps=()):
        path = self.path if path is None else path
        cx, cy, psi = self.camera_pose(x, y, yaw)
        c, s = math.cos(psi), math.sin(psi)
        xm, ym = self._x_m.astype(np.float64), self._y_m.astype(np.float64)
        half = 0.5 * (self.appearance.tape_width if width is None else width)
        field = reference_field(path, cx + c * xm - s * ym, cy + s * xm + c * ym, half,
                                gaps=gaps)
        return np.minimum(field, 1e3).astype(np.float32)


@pytest.mark.parametrize("name, poses", [
    ("tight_loop", [(-0.8, -0.8, 0.0), (1.5, 0.3, 1.4), (0.0, 0.75, math.pi)]),
    ("open_clothoids", [(2.0, 0.5, 1.2), (3.0, 2.0, 0.8)]),
])
def test_rendered_frames_match_the_scalar_distance_field_within_one_grey_level(name, poses):
    camera = CameraIntrinsics(320, 240, 160.0, 160.0, 159.5, 119.5)
    args = (camera, CameraMount(height=0.6), GroundLine(0.0, 0.0, 0.0),
            FloorAppearance(seed=5), "mono8", PATHS[name])
    fast, slow = FloorRenderer(*args), ReferenceRenderer(*args)
    for pose in poses:
        got, want = fast.render(*pose), slow.render(*pose)
        assert np.count_nonzero(want < 100) > 300  # the tape is in the frame
        assert np.max(np.abs(got.astype(int) - want.astype(int))) <= 1
