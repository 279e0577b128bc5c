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
from visionpf_ros.core.vision.settings import NODE_PARAMETERS as DETECTOR_PARAMETERS
from visionpf_ros.core.geometry.mount import MOUNT_PARAMETERS, GroundProjection
from visionpf_ros.core.control.supervisor import PARAMETERS as CONTROLLER_PARAMETERS
from visionpf_ros.experiment.run import load_cases, true_estimates
from visionpf_ros.recording.config import RECORDER_PARAMETERS

CONFIG = Path(__file__).resolve().parent.parent / "config"
EVERY_NODE = "/**/*"  # the shipped files' section for every node (before the nodes' own)
SPECS = {"sim_node": SIM_PARAMETERS, "line_detector": DETECTOR_PARAMETERS,
         "controller": CONTROLLER_PARAMETERS, "recorder": RECORDER_PARAMETERS}


def sections(path: Path) -> dict[str, dict]:
    """Return what each node reads from ``path`` (the mount's section, its own) and declares."""
    tree = paramfile.load_parameter_file(path)
    return {node: {k: v for k, v in paramfile.node_parameters(tree, node).items()
                   if k in SPECS[node]} for node in SPECS}


def test_tilted_yaml_has_the_four_sections_and_every_key_is_a_valid_spec() -> None:
    tree = paramfile.load_parameter_file(CONFIG / "tilted.yaml")
    for node, section in sections(CONFIG / "tilted.yaml").items():
        own = set(tree[f"/**/{node}"]) - {"use_sim_time"}
        unknown = own - set(SPECS[node].names)
        assert not unknown, f"config/tilted.yaml {node}: unknown parameters {sorted(unknown)}"
        SPECS[node].validate(section)
    # the mount is written once, for every node, and each of its keys is one node's
    assert set(tree[EVERY_NODE]) == set(MOUNT_PARAMETERS.names)
    assert not set(tree["/**/sim_node"]) & set(MOUNT_PARAMETERS.names)
    assert not set(tree["/**/line_detector"]) & set(MOUNT_PARAMETERS.names)


def test_tilted_yaml_is_the_issues_scenario() -> None:
    s = sections(CONFIG / "tilted.yaml")
    _, sim = SIM_PARAMETERS.validate(s["sim_node"])
    e = sim.extrinsics
    assert (e.x, e.y, e.z, math.degrees(e.pitch)) == pytest.approx((0.1, 0.0, 0.15, 40.0))
    assert 2 * math.degrees(math.atan(320 / sim.intrinsics.fx)) == pytest.approx(62.0)
    assert sim.line.signed_distance(sim.start.x, sim.start.y) == pytest.approx(0.2)
    assert math.degrees(sim.start.yaw - sim.line.heading) == pytest.approx(20.0)
    _, det = DETECTOR_PARAMETERS.validate(s["line_detector"])
    assert det.mount.enabled and det.mount.extrinsics == e  # believed = true here
    near, far = GroundProjection(e, sim.intrinsics).visible_ground_range()
    assert near < det.mount.max_lookahead < far
    _, ctl = CONTROLLER_PARAMETERS.validate(s["controller"])
    assert ctl.profile.v_d == pytest.approx(0.3) and not ctl.controller.yaw_estimate
    assert ctl.controller.yaw_pivot_x == pytest.approx(e.x / det.mount.virtual_height)
    assert true_estimates(s["sim_node"])["gamma"] == pytest.approx(1.0 / sim.virtual.height)


def test_misalignment_cases_are_valid_overrides() -> None:
    base = sections(CONFIG / "tilted.yaml")
    cases = load_cases(CONFIG / "tilted_misalignment.yaml")
    assert {name.rsplit("_", 1)[1] for name in cases} == {"plain", "est"}
    assert len(cases) == 14
    for case in cases.values():
        for node, values in case.overrides.items():
            SPECS[node].validate({**base[node], **values})


def test_the_mount_is_declared_once_and_every_node_shares_its_specs() -> None:
    from visionpf_ros.core.viz.scene import VISUALIZER_PARAMETERS

    users = {"sim_node": SIM_PARAMETERS, "line_detector": DETECTOR_PARAMETERS,
             "controller": CONTROLLER_PARAMETERS, "visualizer": VISUALIZER_PARAMETERS}
    for node, specs in users.items():
        for spec in specs:
            if spec.name in MOUNT_PARAMETERS:
                mount = MOUNT_PARAMETERS[spec.name]
                assert (spec.default, spec.low, spec.high, spec.description) == (
                    mount.default, mount.low, mount.high, mount.description), (node, spec.name)
    assert set(MOUNT_PARAMETERS.names) <= set(SIM_PARAMETERS.names)
    assert set(MOUNT_PARAMETERS.names) <= set(DETECTOR_PARAMETERS.names)
    doc = (CONFIG.parent / "docs" / "camera_mount.md").read_text(encoding="utf-8")
    assert MOUNT_PARAMETERS.markdown_table() in doc, \
        "docs/camera_mount.md: paste MOUNT_PARAMETERS.markdown_table()"


@pytest.mark.parametrize("name", ["paper.yaml", "track.yaml", "tilted.yaml"])
def test_every_shipped_file_writes_the_mount_once_for_every_node(name: str) -> None:
    tree = paramfile.load_parameter_file(CONFIG / name)
    assert list(tree)[0] == EVERY_NODE and set(tree[EVERY_NODE]) <= set(MOUNT_PARAMETERS.names)
    for key in list(tree)[1:]:
        assert key.startswith("/**/"), f"config/{name}: {key} does not apply under a namespace"
    sim = sections(CONFIG / name)["sim_node"]
    detector = sections(CONFIG / name)["line_detector"]
    # the detector believes the true mount in every shipped file
    assert {k: detector[k] for k in MOUNT_PARAMETERS.names if k in detector} == \
        {k: sim[k] for k in MOUNT_PARAMETERS.names if k in detector}
