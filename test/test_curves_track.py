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

"""The track scenario's files and its evaluation (visionpf_ros/experiment/track.py)."""
import math
from pathlib import Path as FilePath

import numpy as np
import pytest

from visionpf_ros.bringup.params import load_parameter_file, node_parameters
from visionpf_ros.core.geometry.path import Path, path_from_parameters
from visionpf_ros.experiment.run import default_cases_file, load_cases
from visionpf_ros.experiment.track import TrackRun, bends, markdown_table, track_metrics

REPO = FilePath(__file__).resolve().parents[1]
TRACK_YAML = REPO / "config" / "track.yaml"


def test_track_yaml_sections_are_valid_for_every_node():
    from sim_node.config import PARAMETERS as SIM
    from visionpf_ros.core.control.supervisor import PARAMETERS as CONTROLLER
    from visionpf_ros.nodes.line_detector import NODE_PARAMETERS as DETECTOR
    from visionpf_ros.core.viz.scene import VISUALIZER_PARAMETERS as VISUALIZER
    from visionpf_ros.recording.config import RECORDER_PARAMETERS as RECORDER

    tree = load_parameter_file(TRACK_YAML)
    assert set(tree) == {"/**/*", "/**/sim_node", "/**/line_detector", "/**/controller",
                         "/**/recorder", "/**/visualizer"}
    for node, specs in (("sim_node", SIM), ("line_detector", DETECTOR),
                        ("controller", CONTROLLER), ("recorder", RECORDER),
                        ("visualizer", VISUALIZER)):
        section = dict(node_parameters(tree, node, declared=specs))
        section.pop("use_sim_time")
        specs.validate(section)  # raises naming the field
    sim = node_parameters(tree, "sim_node")
    path = path_from_parameters(sim)
    assert path.closed and [round(1 / g.kappa, 9) for g in path.segments if g.kappa] == [1, 1]
    start = path.nearest(sim["start_x"], sim["start_y"])
    assert start.distance == pytest.approx(0.25)  # off the tape, the tape to the left
    assert node_parameters(tree, "controller")["feature_input"] == "curve"
    assert node_parameters(tree, "line_detector")["curvature_enabled"] is True


def test_the_track_has_its_own_cases_by_default():
    assert default_cases_file(TRACK_YAML) == REPO / "config" / "track_cases.yaml"
    assert default_cases_file(REPO / "config" / "paper.yaml").name == "experiment.yaml"
    cases = load_cases(default_cases_file(TRACK_YAML))
    assert list(cases) == ["adaptive_ff", "adaptive_no_ff", "exact"]
    assert [c.controller["curvature_feedforward"] for c in cases.values()] == [True, False, True]


def oval() -> Path:
    return Path.from_waypoints([-2.5, -1, 2.5, -1, 2.5, 1, -2.5, 1], 1.0, closed=True)


def test_metrics_over_the_lap_from_the_first_bend_and_the_lap_after_it():
    path = oval()
    assert bends(path) == [pytest.approx((3.0, 3.0 + math.pi)),
                           pytest.approx((6.0 + math.pi, 6.0 + 2 * math.pi))]
    t = np.arange(0.0, 60.0, 0.02)
    s = 0.5 * t                                  # 0.5 m/s from s = 0
    d = np.where(s < 3.0, 0.2, 0.01 * np.sin(s))  # converged at the first bend
    d = np.where((s > 3.0) & (s < 3.5), 0.04, d)  # a 4 cm bump at its entry
    run = TrackRun("case", t, d, s, np.zeros(1), np.zeros(1), 2)
    m = track_metrics(run, path)
    assert m.max_from_first_bend_cm == pytest.approx(4.0)
    assert m.max_lap_cm == pytest.approx(1.0, abs=1e-3)  # the lap after the first bend
    assert m.rms_lap_cm == pytest.approx(100 * 0.01 / math.sqrt(2), rel=0.02)
    assert m.lap_time_s == pytest.approx(path.length / 0.5, abs=0.05)
    assert m.complete_lap and m.line_lost_events == 2
    table = markdown_table([m])
    assert table.count("\n") == 2 and "| case | 1.1" not in table


def test_an_incomplete_lap_is_reported():
    path = oval()
    t = np.arange(0.0, 20.0, 0.02)
    run = TrackRun("short", t, np.zeros_like(t), 0.5 * t, np.zeros(1), np.zeros(1), 0)
    m = track_metrics(run, path)
    assert not m.complete_lap and math.isnan(m.lap_time_s)
