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

"""config/tilted.yaml and config/tilted_misalignment.yaml against every node's specs."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from sim_node.config import PARAMETERS as SIM_PARAMETERS
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.core.vision.ground_detection import NODE_PARAMETERS as DETECTOR_PARAMETERS
from visionpf_ros.core.geometry.mount import GroundProjection
from visionpf_ros.core.control.supervisor import PARAMETERS as CONTROLLER_PARAMETERS
from visionpf_ros.experiment.run import load_cases, true_estimates
from visionpf_ros.recording.config import RECORDER_PARAMETERS

CONFIG = Path(__file__).resolve().parent.parent / "config"
SPECS = {"sim_node": SIM_PARAMETERS, "line_detector": DETECTOR_PARAMETERS,
         "controller": CONTROLLER_PARAMETERS, "recorder": RECORDER_PARAMETERS}


def sections(path: Path) -> dict[str, dict]:
    tree = paramfile.load_parameter_file(path)
    return {node: {k: v for k, v in tree[node].items() if k != "use_sim_time"}
            for node in SPECS}


def test_tilted_yaml_has_the_four_sections_and_every_key_is_a_valid_spec() -> None:
    for node, section in sections(CONFIG / "tilted.yaml").items():
        unknown = set(section) - set(SPECS[node].names)
        assert not unknown, f"config/tilted.yaml {node}: unknown parameters {sorted(unknown)}"
        SPECS[node].validate(section)


def test_tilted_yaml_is_the_issues_scenario() -> None:
    s = sections(CONFIG / "tilted.yaml")
    _, sim = SIM_PARAMETERS.validate(s["sim_node"])
    e = sim.extrinsics
    assert (e.x, e.y, e.z, math.degrees(e.pitch)) == pytest.approx((0.1, 0.0, 0.15, 40.0))
    assert 2 * math.degrees(math.atan(320 / sim.intrinsics.fx)) == pytest.approx(62.0)
    assert sim.line.signed_distance(sim.start.x, sim.start.y) == pytest.approx(0.2)
    assert math.degrees(sim.start.yaw - sim.line.heading) == pytest.approx(20.0)
    _, det = DETECTOR_PARAMETERS.validate(s["line_detector"])
    assert det.ground.enabled and det.ground.extrinsics == e  # believed = true here
    near, far = GroundProjection(e, sim.intrinsics).visible_ground_range()
    assert near < det.ground.max_lookahead < far
    _, ctl = CONTROLLER_PARAMETERS.validate(s["controller"])
    assert ctl.profile.v_d == pytest.approx(0.3) and not ctl.controller.yaw_estimate
    assert ctl.controller.yaw_pivot_x == pytest.approx(e.x / det.ground.virtual_height)
    assert true_estimates(s["sim_node"])["gamma"] == pytest.approx(1.0 / sim.virtual.height)


def test_misalignment_cases_are_valid_overrides() -> None:
    base = sections(CONFIG / "tilted.yaml")
    cases = load_cases(CONFIG / "tilted_misalignment.yaml")
    assert {name.rsplit("_", 1)[1] for name in cases} == {"plain", "est"}
    assert len(cases) == 14
    for case in cases.values():
        for node, values in case.overrides.items():
            SPECS[node].validate({**base[node], **values})
