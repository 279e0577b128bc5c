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
The simulator's parameters (sim_node.config), without DDS.

The specs against the docs and config/paper.yaml, the configuration they build, and its
cross-field rules.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from _packaging_helpers import imports_under
from sim_node.config import PARAMETERS, SimConfig
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount
from visionpf_ros.core.parameters import ParameterError
from visionpf_ros.core.control.robot import RobotParams

REPO = Path(__file__).resolve().parent.parent
ROS_FREE = ("sim_node/config.py", "sim_node/lockstep.py", "sim_node/odometry.py",
            "sim_node/simulation.py", "sim_node/physics.py", "sim_node/render.py",
            "sim_node/floors.py")
ROS_PACKAGES = {"rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "nav_msgs", "rosgraph_msgs",
                "rcl_interfaces", "builtin_interfaces"}
# What `ros2 param set` may change during a run; everything else is read-only.
LIVE = {"rate_factor", "lockstep_wait_for_features", "lockstep_timeout", "duration",
        "torque_limit", "torque_timeout", "lateral_force_limit", "odom_wheel_speed_noise"}


def test_the_docs_table_is_generated_from_the_specs() -> None:
    doc = (REPO / "docs" / "simulator.md").read_text(encoding="utf-8")
    assert PARAMETERS.markdown_table() in doc, \
        "docs/simulator.md: paste sim_node.config.PARAMETERS.markdown_table()"


def test_paper_yaml_section_is_valid_and_repeats_the_defaults() -> None:
    section = paramfile.node_parameters(
        paramfile.load_parameter_file(REPO / "config" / "paper.yaml"), "sim_node")
    assert section.pop("use_sim_time") is False
    unknown = set(section) - set(PARAMETERS.names)
    assert not unknown, f"config/paper.yaml sim_node: unknown parameters {sorted(unknown)}"
    values, _ = PARAMETERS.validate(section)
    assert values == PARAMETERS.defaults()  # the defaults are the paper's scenario
    assert set(section) == set(PARAMETERS.names), "paper.yaml lists every simulator parameter"


def test_live_and_read_only_parameters() -> None:
    assert {s.name for s in PARAMETERS if not s.read_only} == LIVE


def test_the_defaults_build_the_papers_scenario() -> None:
    cfg: SimConfig = PARAMETERS.build()
    assert cfg.physics.robot == RobotParams(10.0, 1.0, 0.5, 0.25)
    assert (cfg.physics.torque_limit, cfg.physics.physics_dt) == (20.0, 0.001)
    assert cfg.line.heading == pytest.approx(math.pi / 4) and cfg.line.y0 == 0.0
    assert cfg.intrinsics == CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5,
                                              (0.0,) * 5)
    assert cfg.mount == CameraMount(1.0, 0.0, 0.0, 0.0)
    assert (cfg.start.x, cfg.start.y, cfg.start.yaw, cfg.start.speed) == (0.0, -2.0, 0.0, 0.0)
    t = cfg.timing
    assert (t.control_ns, t.odom_ns, t.image_ns, cfg.steps_per_period) == (
        10_000_000, 20_000_000, 100_000_000, 10)
    # mono8 shows the colours' luma
    assert cfg.appearance.tape_intensity == pytest.approx(40.0)
    assert cfg.appearance.floor_intensity == pytest.approx(170.0)
    look = PARAMETERS.build({"tape_color_rgb": [255.0, 0.0, 0.0]}).appearance
    assert look.tape_intensity == pytest.approx(0.299 * 255.0)


@pytest.mark.parametrize("values, field, words", [
    ({"odom_period": 0.015}, "odom_period", "whole multiple of control_period"),
    ({"image_period": 0.025}, "image_period", "whole multiple of control_period"),
    ({"physics_dt": 0.003}, "physics_dt", "must divide control_period"),
    ({"physics_dt": 1.00000005e-3}, "physics_dt", "whole nanoseconds"),
])
def test_cross_field_rules_name_the_field(values, field, words) -> None:
    with pytest.raises(ParameterError, match=words) as err:
        PARAMETERS.validate(values)
    assert err.value.name == field


@pytest.mark.parametrize("values, message", [
    ({"timing_mode": "fast"}, "timing_mode: must be one of"),
    ({"encoding": "yuv"}, "encoding: must be one of"),
    ({"mass": 0.0}, r"mass: must be in \[0.01"),
    ({"tape_color_rgb": [1.0, 2.0]}, "tape_color_rgb: must have 3 elements"),
    ({"floor_color_rgb": [1.0, 2.0, 300.0]}, r"floor_color_rgb: must be in \[0.0, 255.0\]"),
    ({"distortion": [0.1, 0.0]}, "distortion: must have 0 or 4 or 5 elements"),
    ({"line_direction": 0}, "direction must be"),
    ({"duration": float("nan")}, "duration: must be finite"),
])
def test_bad_values_are_rejected_with_a_reason(values, message) -> None:
    with pytest.raises(ValueError, match=message):
        PARAMETERS.validate(values)


def test_valid_variants_build() -> None:
    cfg = PARAMETERS.build({"distortion": [], "line_direction": -1, "physics_dt": 0.0005,
                            "odom_period": 0.05, "encoding": "bgr8"})
    assert cfg.intrinsics.distortion == () and cfg.steps_per_period == 20
    assert cfg.line.heading == pytest.approx(-3 * math.pi / 4)


def test_the_plain_python_parts_import_no_ros() -> None:
    found = [str(site) for site in imports_under(*ROS_FREE) if site.top in ROS_PACKAGES]
    assert not found, "\n".join(found)
