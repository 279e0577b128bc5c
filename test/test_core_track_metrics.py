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

"""Track metrics of the core closed loop (sim_node.closed_loop): its trace holds the truth."""
from __future__ import annotations

import math
from pathlib import Path as FilePath

import numpy as np
import pytest

from sim_node.world import load_world
from visionpf_ros import plugins
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.core.geometry.path import Path
from visionpf_ros.core.run_metrics import FALSE_LINE_BOUND, RunTrace, trace_metrics
from visionpf_ros.experiment.track import tape_path
from visionpf_ros.sweep.spec import node_values

REPO = FilePath(__file__).resolve().parents[1]


def test_trace_metrics_count_the_line_losses_and_false_lines_the_trace_holds():
    n_ticks, n_odom = 400, 200                      # 4 s: ticks every 10 ms, odometry 20 ms
    lost = np.zeros(n_ticks, bool)
    lost[100:150] = lost[250:260] = True            # two losses
    d = np.full(n_odom, 0.01)
    d[160:170] = FALSE_LINE_BOUND + 0.05            # off the tape while the line is held
    straight = Path.from_waypoints([0.0, 0.0, 10.0, 0.0], 0.0, closed=False)
    t_odom = np.arange(n_odom) * 20_000_000
    trace = RunTrace(torque_left=[0.0] * n_ticks, torque_right=[0.0] * n_ticks,
                     line_lost=list(lost), truth_t_ns=list(t_odom),
                     pose_x=list(0.02 * np.arange(n_odom)), pose_y=list(d),
                     pose_yaw=[0.0] * n_odom, path_d=list(d), path_heading=[0.0] * n_odom,
                     path_s=list(0.02 * np.arange(n_odom)), control_period=0.01)
    metrics = trace_metrics(trace, "synthetic", straight)
    assert metrics.line_lost_events == 2
    assert metrics.false_line_events == 1
    assert metrics.cross_track_max_cm == pytest.approx(100 * (FALSE_LINE_BOUND + 0.05))
    assert metrics.end_overshoot_m == pytest.approx(0.02 * (n_odom - 1) - 10.0)


def test_the_core_loop_on_the_scurve_world_measures_its_track_to_the_tape_end():
    world = REPO / "config" / "worlds" / "scurve.yaml"
    tree = paramfile.merge_trees(paramfile.load_parameter_file(REPO / "config" / "track.yaml"),
                                 {"sim_node": {"world_file": str(world), "duration": 12.0,
                                               "timing_mode": "lockstep"},
                                  # no stop at the end it sees: the robot rolls past it
                                  # (the stop at the end: test_floor_closed_loop.py)
                                  "controller": {"v_d": 1.0, "regulate_tape_end": False}})
    trace = plugins.closed_loop().run(*(node_values(tree, n) for n in SYSTEM.closed_loop))
    path = tape_path(node_values(tree, "sim_node"))
    assert path.length == pytest.approx(load_world(world).tapes[0].path.length)
    metrics = trace_metrics(trace, "scurve", path)
    # followed to its end within a few cm, then stopped past it (the tape's end is lost line)
    assert 0.0 < metrics.cross_track_rms_cm < metrics.cross_track_max_cm < 10.0
    assert metrics.false_line_events == 0
    assert 0.0 < metrics.end_overshoot_m < 2.0
    assert math.isnan(trace.path_d[-1])             # past the open end: no cross-track
