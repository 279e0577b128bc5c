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
The floor pipeline in the closed loop on the worlds (issues 28 and 30), core fidelity.

config/track.yaml (the worlds' parameters: a downward camera 1 m up, the floor pipeline) on
the oval follows the tape within 1.5 cm RMS without losing it, and on the S-curve world stops
within 5 cm of the tape's end (the end read in the image, /tape_end) with the issue's
cross-track bounds.
"""
from __future__ import annotations

from pathlib import Path as FilePath

import pytest

from visionpf_ros import plugins
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.core.run_metrics import trace_metrics
from visionpf_ros.experiment.track import tape_path
from visionpf_ros.sweep.spec import node_values

REPO = FilePath(__file__).resolve().parents[1]
TRACK = REPO / "config" / "track.yaml"


def run(overrides: dict):
    tree = paramfile.merge_trees(paramfile.load_parameter_file(TRACK), overrides)
    trace = plugins.closed_loop().run(*(node_values(tree, n) for n in SYSTEM.closed_loop))
    return trace_metrics(trace, "floor", tape_path(node_values(tree, "sim_node")))


def test_the_floor_pipeline_follows_the_oval_from_its_start_round_the_first_bend():
    # 25 s at 0.5 m/s: 0.25 m off onto the tape, the bottom straight, the first bend and on
    metrics = run({"sim_node": {"duration": 25.0, "timing_mode": "lockstep"}})
    assert metrics.cross_track_rms_cm <= 1.5
    assert metrics.cross_track_max_cm <= 3.0
    assert metrics.line_lost_events == 0 and metrics.false_line_events == 0


@pytest.mark.parametrize("v_d, duration", [(0.5, 18.0), (1.0, 14.0)])
def test_the_floor_pipeline_stops_at_the_scurve_tapes_end(v_d, duration):
    world = REPO / "config" / "worlds" / "scurve.yaml"
    metrics = run({"sim_node": {"world_file": str(world), "duration": duration,
                                "timing_mode": "lockstep"},
                   "controller": {"v_d": v_d}})
    assert abs(metrics.end_overshoot_m) <= 0.05
    assert metrics.cross_track_rms_cm <= 1.5
    assert metrics.cross_track_max_cm <= 3.0
    assert metrics.false_line_events == 0
