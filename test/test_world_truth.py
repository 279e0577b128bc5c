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

"""Ground truth that follows the robot's tape (sim_node.ground_truth) and its message."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim_node.config import PARAMETERS
from sim_node.ground_truth import PAST_END, PathTracker
from sim_node.messages import SensorMessages
from sim_node.simulation import Simulation
from visionpf_ros.core.geometry.camera import CameraIntrinsics, GroundLine
from visionpf_ros.core.geometry.path import Path

# a figure-eight that starts at its crossing, (0, 0)
EIGHT = Path.from_waypoints([0, 0, 2, 1.5, 2, -1.5, -2, 1.5, -2, -1.5], 0.5, closed=True)


def drive(tracker: PathTracker, path: Path, s_values, offset: float = 0.03):
    """Error along poses ``offset`` right of the path (the path to the robot's left)."""
    out = []
    for s in s_values:
        x, y = path.points(np.array([s]))
        p = path.nearest_in(float(x[0]), float(y[0]), s - 1e-6, s + 1e-6)
        nx, ny = -math.sin(p.heading), math.cos(p.heading)
        out.append(tracker.error(p.x - offset * nx, p.y - offset * ny, p.heading))
    return out


def test_the_figure_eight_is_followed_through_its_crossing_on_its_own_branch():
    s_values = np.arange(0.0, 2.0 * EIGHT.length, 0.02)  # two laps at 1 m/s, 50 Hz
    errors = drive(PathTracker([(None, EIGHT)]), EIGHT, s_values)
    distances = np.array([e.distance for e in errors])
    assert distances == pytest.approx(0.03, abs=1e-6)  # never the other branch's offset
    s = np.array([e.s for e in errors])
    steps = np.diff(s)
    steps = steps[np.abs(steps) < 0.5 * EIGHT.length]  # the lap wraps once
    assert steps == pytest.approx(0.02, abs=1e-6)
    assert all(abs(e.heading) < 1e-6 for e in errors)


def test_a_robot_starting_at_the_crossing_takes_the_branch_it_heads_along():
    s_other = next(s for s in EIGHT.crossings[0] if 1.0 < s < EIGHT.length - 1.0)
    for heading, s_expected in ((math.atan2(1.5, 2.0), 0.0), (math.atan2(1.5, -2.0), s_other)):
        error = PathTracker([(None, EIGHT)]).error(0.0, 0.0, heading)
        ds = (error.s - s_expected + 0.5 * EIGHT.length) % EIGHT.length - 0.5 * EIGHT.length
        assert abs(ds) < 0.05 and abs(error.heading) < 1e-6


def test_past_an_open_end_the_error_is_nan_with_a_flag_and_s_runs_on():
    line = Path.from_waypoints([0, 0, 2, 0], 0.0, closed=False)
    tracker = PathTracker([(None, line)])
    on = tracker.error(1.9, -0.05, 0.0)
    assert on.distance == pytest.approx(0.05) and on.flag == ""
    past = tracker.error(2.6, 0.3, 0.0)
    assert math.isnan(past.distance) and math.isnan(past.heading)
    assert past.flag == PAST_END and past.s == pytest.approx(2.6)
    before = PathTracker([(None, line)]).error(-0.4, 0.0, 0.0)
    assert before.flag == "before_start" and before.s == pytest.approx(-0.4)


def test_at_a_t_junction_past_the_stem_s_end_the_bar_takes_over():
    stem = Path.from_waypoints([0, -2, 0, 0], 0.0, closed=False)   # ends on the bar
    bar = Path.from_waypoints([-2, 0, 2, 0], 0.0, closed=False)
    tracker = PathTracker([(None, stem), (None, bar)])
    for y in np.arange(-1.0, -0.04, 0.02):
        assert tracker.error(0.02, y, math.pi / 2).tape == 0
    # the robot turned right at the junction: past the stem's end, along the bar
    for x in np.arange(0.02, 0.3, 0.02):
        joined = tracker.error(x, -0.04, 0.0)
    joined = tracker.error(0.3, -0.04, 0.0)
    assert joined.tape == 1 and joined.flag == "" and joined.distance == pytest.approx(0.04)
    assert joined.s == pytest.approx(2.3)
    line = PathTracker([(GroundLine.from_slope_intercept(1.0, 0.0), None)])
    assert line.error(0.0, -2.0, 0.0).distance == pytest.approx(math.sqrt(2.0))


def test_the_message_says_past_end_in_its_frame_and_the_simulation_publishes_it(tmp_path):
    msgs = SensorMessages(CameraIntrinsics(64, 48, 16.0, 16.0, 31.5, 23.5), "mono8")
    t = msgs.clock(0).clock
    assert msgs.fill_path_error(t, (0.1, 0.0, 1.0)).header.frame_id == "world"
    msg = msgs.fill_path_error(t, (math.nan, math.nan, 3.2), PAST_END)
    assert msg.header.frame_id == "world/past_end" and math.isnan(msg.point.x)
    # a robot that starts beyond the S-curve's end
    world = tmp_path / "w.yaml"
    world.write_text("tapes: [{type: waypoints, points: [[0, 0], [1, 0]]}]\n"
                     "robots: [{name: r, x: 1.5, y: 0.0, yaw: 0.0}]\n", encoding="utf-8")
    sim = Simulation(PARAMETERS.build({"world_file": str(world), "noise_sigma": 0.0}))
    sensors = sim.sensors()
    assert sensors.path_flag == PAST_END and math.isnan(sensors.path_error[0])
    assert sensors.path_error[2] == pytest.approx(1.5)
