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
Curved tape paths in the simulator: parameters, rendering, true features, path error.

Without DDS (sim_node.config, sim_node.render, sim_node.simulation), plus the node's start-up
rejection of an invalid path file.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path as FilePath

import numpy as np
import pytest

from _packaging_helpers import source_tree_env
from sim_node.config import PARAMETERS
from sim_node.render import FloorAppearance, FloorRenderer
from sim_node.simulation import Simulation
from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, GroundLine, wrap_angle
from visionpf_ros.core.geometry.path import Path

REPO = FilePath(__file__).resolve().parents[1]
CAMERA = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
CLEAN = FloorAppearance(floor_contrast=0.0, noise_sigma=0.0)
OVAL = {"path_type": "waypoints"}  # the defaults are config/track.yaml's oval


def renderer(path: Path) -> FloorRenderer:
    return FloorRenderer(CAMERA, CameraMount(), GroundLine(0.0, 0.0, 0.0), CLEAN, "mono8", path)


def world_of_pixels(r: FloorRenderer, x, y, yaw):
    """World floor point under every pixel's centre (mount frame rotated and shifted)."""
    from sim_node.render import floor_points_in_mount_frame
    xm, ym = floor_points_in_mount_frame(CAMERA, 1.0)
    c, s = math.cos(yaw), math.sin(yaw)
    return x + c * xm - s * ym, y + s * xm + c * ym


def test_circle_tape_has_constant_width_and_lies_on_the_circle():
    path = Path.arc(0.0, 0.0, 1.0)
    r = renderer(path)
    cov = r.tape_coverage(1.0, 0.0, math.pi / 2)
    wx, wy = world_of_pixels(r, 1.0, 0.0, math.pi / 2)
    radial = np.abs(np.hypot(wx, wy) - 1.0)
    assert np.all(cov[radial < 0.02] == 1.0)      # inside the 5 cm tape
    assert np.all(cov[radial > 0.031] == 0.0)     # outside it (+ one pixel footprint)
    img = r.render(1.0, 0.0, math.pi / 2)
    assert img[radial < 0.02].mean() == pytest.approx(40.0, abs=1.0)
    assert img[radial > 0.05].mean() == pytest.approx(170.0, abs=1.0)


def test_open_path_ends_square_and_a_hairpin_shows_both_branches():
    # hairpin: y = 0 and y = 0.3 joined at x = 2 by a half circle; ends at x = 0
    path = Path.from_waypoints([0, 0, 2, 0, 2, 0.3, 0, 0.3], 0.15, closed=False)
    r = renderer(path)
    cov = r.tape_coverage(0.0, 0.15, 0.0)   # camera above the two open ends
    wx, wy = world_of_pixels(r, 0.0, 0.15, 0.0)
    on_branches = (np.minimum(np.abs(wy), np.abs(wy - 0.3)) < 0.02)
    assert np.all(cov[on_branches & (wx > 0.01)] == 1.0)
    assert np.all(cov[wx < -0.01] == 0.0)   # nothing before the ends: the tape stops
    assert np.all(cov[(np.abs(wy - 0.15) < 0.1) & (wx < 1.8)] == 0.0)  # floor between them


def test_simulation_publishes_the_curved_features_and_the_path_error():
    sim = Simulation(PARAMETERS.build({**OVAL, "start_x": 0.5, "start_y": -1.2,
                                       "start_yaw": 0.1}))
    s = sim.sensors()
    path = sim.config.path
    rho, theta, _, _ = path.features(*s.pose, sim.config.mount)
    assert s.features == (rho, theta)
    assert s.features[0] == pytest.approx(0.2)             # the tape 0.2 m to the left
    assert s.features[1] == pytest.approx(-0.1)
    assert s.path_error == pytest.approx((0.2, -0.1, 2.0))  # the oval starts at (-1.5, -1)


def test_line_path_error_is_the_signed_distance_heading_error_and_abscissa():
    sim = Simulation(PARAMETERS.build({}))  # the paper's line y = x, robot at (0, -2)
    d, heading, s = sim.sensors().path_error
    assert d == pytest.approx(math.sqrt(2.0))
    assert heading == pytest.approx(math.pi / 4)
    assert s == pytest.approx(-math.sqrt(2.0))


def test_arc_parameters_build_a_circle():
    cfg = PARAMETERS.build({"path_type": "arc", "path_circle_center": [1.0, 2.0],
                            "path_circle_radius": 0.5})
    assert cfg.path.closed and cfg.path.length == pytest.approx(math.pi)
    p = cfg.path.nearest(1.0, 2.6)
    assert p.distance == pytest.approx(0.1) and p.kappa == pytest.approx(2.0)


@pytest.mark.parametrize("values, match", [
    ({"path_waypoints": [0.0, 0.0]}, "path_waypoints needs at least 3 points"),
    ({"path_waypoints": [0.0, 0.0, 1.0, 0.0, 1.0]}, "path_waypoints needs x, y pairs"),
    ({"path_waypoints": [0.0, 0.0, 1.0, float("nan")]}, "path_waypoints: must be finite"),
    ({"path_fillet_radius": 1.5}, "path_fillet_radius 1.5 m is too large"),
    ({"path_type": "arc", "path_arc_angle": 0.0}, "path_arc_angle"),
    ({"path_type": "spline"}, "path_type"),
])
def test_invalid_paths_are_rejected_naming_the_field(values, match):
    with pytest.raises(ValueError, match=match):
        PARAMETERS.build({**OVAL, **values})


@pytest.mark.slow
def test_the_node_refuses_to_start_on_an_invalid_path_file(tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("sim_node:\n  ros__parameters:\n    path_type: waypoints\n"
                      "    path_waypoints: [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0]\n"
                      "    path_fillet_radius: 0.8\n")
    env = source_tree_env()
    proc = subprocess.run([sys.executable, "-c",
                           "import sys; from sim_node.node import main; sys.exit(main())",
                           "--ros-args", "--params-file", str(params)],
                          env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert "path_fillet_radius 0.8 m is too large" in proc.stderr + proc.stdout


def test_true_heading_error_is_continuous_along_the_oval():
    path = Path.from_waypoints([-2, -1, 2, -1, 2, 1, -2, 1], 1.0, closed=True)
    s = np.linspace(0, path.length, 400, endpoint=False)
    x, y = path.points(s)
    headings = [path.nearest(a, b).heading for a, b in zip(x, y)]
    steps = [abs(wrap_angle(b - a)) for a, b in zip(headings, headings[1:])]
    assert max(steps) < 2 * math.pi / 400 * 2.5


@pytest.mark.slow
def test_block_culling_gives_the_coverage_of_the_full_distance_field():
    path = Path.from_waypoints([-2, -1, 2, -1, 2, 1, -2, 1], 1.0, closed=True)
    r = renderer(path)
    for pose in [(2.0, 0.0, 1.5), (0.0, -1.0, 0.0), (2.5, 1.2, 2.0)]:
        wx, wy = world_of_pixels(r, *pose)
        full = path.distance_field(wx, wy, 0.025)
        want = np.clip(0.5 + (0.025 - full) * 160.0, 0.0, 1.0)  # footprint 1/160 m at h = 1
        np.testing.assert_allclose(r.tape_coverage(*pose), want, atol=1e-4)
