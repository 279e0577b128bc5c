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
A forward camera started with the tape out of view finds it (issue 28, round 8).

worlds/oval.yaml starts the robot 25 cm outside the bottom straight. config/tilted_track.yaml's
forward camera sees the floor 0.17-0.63 m ahead, +-0.09 m wide at its near edge and +-0.30 m at
its far edge: the tape shows only at the far corner, about 2 tape widths of it, and the detector
finds no line (it does from 22 cm). Without a search the robot brakes and waits there for ever;
``start_search_turn_rate`` turns it left until the tape comes into view.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sim_node import closed_loop
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.core.control import supervisor as sup_module
from visionpf_ros.experiment import run as experiment
from visionpf_ros.sweep.spec import node_values

CONFIG = Path(__file__).resolve().parent.parent / "config"
TILTED_TRACK = CONFIG / "tilted_track.yaml"
OVAL = CONFIG / "worlds" / "oval.yaml"


def _at_rest_without_a_line(frame: bool = True, **values):
    """Return a supervisor at rest whose odometry is fresh, after one frame without a line."""
    sup = sup_module.ControllerSupervisor(sup_module.PARAMETERS.build(values))
    assert sup.on_odometry(0.0, 0.0, 0.0, 0.0) is None
    if frame:
        assert sup.on_features(0.0, math.nan, math.nan, 0.0, 0.0) is None
    return sup


def _step(sup, now: float):
    assert sup.on_odometry(now, 0.0, 0.0, now) is None
    return sup.step(now)


def test_no_line_at_the_start_turns_left_for_one_full_turn() -> None:
    sup = _at_rest_without_a_line(start_search_turn_rate=0.5)
    r = _step(sup, 0.01)
    assert sup.mode == "brake" and r.state["searching"] == 1.0
    assert r.state["w_cmd"] == 0.5 and r.state["u_dif"] > 0.0   # left: tau_right > tau_left
    r = _step(sup, 0.01 + 2.0 * math.pi / 0.5 + 0.01)
    assert r.state["searching"] == 0.0 and r.state["w_cmd"] == 0.0


def test_the_start_search_is_off_by_default_and_waits_for_a_frame() -> None:
    r = _step(_at_rest_without_a_line(), 0.01)
    assert r.state["braking"] == 1.0 and r.state["w_cmd"] == 0.0
    # before the first frame the camera has not looked yet: no turn
    r = _step(_at_rest_without_a_line(frame=False, start_search_turn_rate=0.5), 0.01)
    assert r.state["braking"] == 1.0 and r.state["w_cmd"] == 0.0


def test_the_first_valid_frame_ends_the_start_search_for_good() -> None:
    sup = _at_rest_without_a_line(start_search_turn_rate=0.5)
    assert _step(sup, 0.01).state["w_cmd"] == 0.5
    assert sup.on_features(0.02, 0.2, -0.2, 0.9, 0.02) is None
    assert _step(sup, 0.02).state["active"] == 1.0 and sup.mode == "control"
    # the line lost later: the loss's own search (search_turn_rate, off here), not the start's
    assert sup.on_features(0.03, math.nan, math.nan, 0.0, 0.03) is None
    now = 0.03
    while sup.mode == "control":
        now += 0.01
        r = _step(sup, now)
    assert sup.mode == "brake" and r.state["w_cmd"] == 0.0


def _oval_trace(start_search: float, duration: float):
    base = paramfile.merge_trees(paramfile.load_parameter_file(TILTED_TRACK), {
        "sim_node": {"world_file": str(OVAL)},
        "controller": {"start_search_turn_rate": start_search}})
    case = experiment.load_cases(experiment.default_cases_file(TILTED_TRACK))["adaptive_ff"]
    tree = experiment.case_tree(base, case, Path("unused"), duration, 0, 0.5)
    return closed_loop.run(*(node_values(tree, n) for n in SYSTEM.closed_loop))


@pytest.mark.slow  # a 12 sim s closed loop with a forward camera's frames
def test_the_forward_camera_finds_the_oval_25_cm_beside_it_and_follows_it() -> None:
    trace = _oval_trace(0.5, 12.0)
    t = np.asarray(trace.truth_t_ns) * 1e-9
    d, s = np.asarray(trace.path_d), np.asarray(trace.path_s)
    assert abs(d[0]) > 0.24                       # the start: 25 cm beside the tape
    assert s[-1] > 4.0, s[-1]                     # past the first bend's start (s = 3 m)
    on_tape = t >= 5.0                            # the approach done
    assert np.max(np.abs(d[on_tape])) <= 0.04, np.max(np.abs(d[on_tape]))
    lost = np.asarray(trace.line_lost, dtype=bool)
    ticks = np.arange(len(lost)) * trace.control_period
    found = int(np.argmin(lost))                  # the first tick with a line
    assert ticks[found] < 2.0, ticks[found]
    # the tape first seen at the view's far corner (11-18 cm of it) may slip out of view
    # while the robot turns onto it; from 3 s on it is held, through the first bend
    assert lost[found:].sum() * trace.control_period <= 2.0
    assert not lost[ticks >= 3.0].any(), ticks[ticks >= 3.0][lost[ticks >= 3.0]][:5]


def test_without_the_start_search_the_robot_waits_beside_the_oval() -> None:
    trace = _oval_trace(0.0, 3.0)
    assert all(trace.line_lost) and abs(trace.pose_x[-1] - trace.pose_x[0]) < 0.01
