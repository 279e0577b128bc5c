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
The simulated world's parameters: the robot, the tape and the start (the truth of a run).

``SCENARIO_PARAMETERS`` is the one declaration of what the simulator simulates besides its
clocks, camera image and floor: sim_node declares these specs (``sim_node.config``), and the
tools that need a run's truth (the sweep's factors, the experiment's reference estimates)
build it from the same specs and the same values, so that a default lives in one place.
``WORLD_PARAMETERS`` adds the camera mount (``geometry.mount.MOUNT_PARAMETERS``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional

from .control.robot import RobotParams
from .geometry.camera import GroundLine
from .geometry.mount import MOUNT_PARAMETERS, MountConfig
from .geometry.path import PATH_DEFAULTS, PATH_TYPES, Path, path_from_parameters
from .parameters import ParameterSet, ParamSpec, merge_sets, pick


@dataclass(frozen=True)
class Scenario:
    """The robot, the tape (the line y = a x + b, or a curved path) and the start."""

    robot: RobotParams
    line_a: float
    line_b: float
    line_direction: int       # +1: travel towards increasing x, -1: decreasing x
    line: GroundLine
    path: Optional[Path]      # None: the tape is ``line``
    start_x: float
    start_y: float
    start_yaw: float
    start_speed: float


def _build(v: Mapping[str, Any]) -> Scenario:
    robot = RobotParams(v["mass"], v["inertia"], v["half_track"], v["wheel_radius"])
    return Scenario(robot, v["line_a"], v["line_b"], v["line_direction"],
                    GroundLine.from_slope_intercept(v["line_a"], v["line_b"],
                                                    v["line_direction"]),
                    path_from_parameters(v), v["start_x"], v["start_y"], v["start_yaw"],
                    v["start_speed"])


_ROBOT, _PATH = RobotParams(), PATH_DEFAULTS


def _fixed(name: str, default: Any, description: str, unit: str = "", **kw: Any) -> ParamSpec:
    return ParamSpec(name, default, description, unit, read_only=True, **kw)


ROBOT_NAMES = ("mass", "inertia", "half_track", "wheel_radius")

SCENARIO_PARAMETERS: ParameterSet[Scenario] = ParameterSet((
    _fixed("mass", _ROBOT.mass, "m: mass of the simulated robot", "kg", low=0.01, high=1.0e4),
    _fixed("inertia", _ROBOT.inertia, "I: yaw inertia of the robot about its centre",
           "kg m^2", low=1.0e-4, high=1.0e4),
    _fixed("half_track", _ROBOT.half_track, "l: half the distance between the wheels", "m",
           low=0.01, high=10.0),
    _fixed("wheel_radius", _ROBOT.wheel_radius, "r: wheel radius", "m", low=0.005, high=5.0),
    _fixed("line_a", 1.0, "the line y = a x + b: slope a", low=-1.0e3, high=1.0e3),
    _fixed("line_b", 0.0, "the line y = a x + b: intercept b", "m", low=-1.0e3, high=1.0e3),
    _fixed("line_direction", 1, "+1: travel towards increasing x, -1: decreasing x",
           low=-1, high=1),
    _fixed("path_type", _PATH["path_type"], "the tape: line (y = a x + b above, the "
           "paper's), arc (circle or arc below) or waypoints (a polyline with filleted corners, "
           "docs/curved_paths.md)", choices=PATH_TYPES),
    _fixed("path_circle_center", _PATH["path_circle_center"], "arc: centre (x, y)", "m",
           low=-1.0e4, high=1.0e4, length=(2,)),
    _fixed("path_circle_radius", _PATH["path_circle_radius"], "arc: radius", "m", low=0.01,
           high=1.0e4),
    _fixed("path_arc_start", _PATH["path_arc_start"], "arc: angle of its start point around "
           "the centre", "rad", low=-10.0, high=10.0),
    _fixed("path_arc_angle", _PATH["path_arc_angle"], "arc: swept angle, negative clockwise; "
           "+-2 pi is a closed circle", "rad", low=-2.0 * math.pi, high=2.0 * math.pi),
    _fixed("path_waypoints", _PATH["path_waypoints"], "waypoints: x0, y0, x1, y1, ... "
           "travelled in this order", "m", low=-1.0e4, high=1.0e4, type="double_array"),
    _fixed("path_fillet_radius", _PATH["path_fillet_radius"], "waypoints: radius of the arc "
           "that rounds every corner", "m", low=0.0, high=1.0e4),
    _fixed("path_closed", _PATH["path_closed"], "waypoints: the path also joins the last point "
           "to the first"),
    _fixed("start_x", 0.0, "start position x (world)", "m", low=-1.0e4, high=1.0e4),
    _fixed("start_y", -2.0, "start position y (world)", "m", low=-1.0e4, high=1.0e4),
    _fixed("start_yaw", 0.0, "start yaw", "rad", low=-10.0, high=10.0),
    _fixed("start_speed", 0.0, "start forward speed", "m/s", low=-10.0, high=10.0),
), _build)


@dataclass(frozen=True)
class World:
    """A run's truth: the scenario and the real camera mount."""

    scenario: Scenario
    camera: MountConfig


WORLD_PARAMETERS: ParameterSet[World] = merge_sets(
    SCENARIO_PARAMETERS, MOUNT_PARAMETERS, builder=lambda v: World(
        SCENARIO_PARAMETERS.builder(pick(v, SCENARIO_PARAMETERS.names)),
        MOUNT_PARAMETERS.builder(pick(v, MOUNT_PARAMETERS.names))))


def world_of(sim: Mapping[str, Any]) -> tuple[dict[str, Any], World]:
    """
    Return the world a simulator section describes: (its checked values, the World).

    ``sim`` is a sim_node parameter section (its other parameters are ignored); what it
    leaves out takes the specs' defaults. ParameterError naming the field if a value is bad.
    """
    return WORLD_PARAMETERS.validate({k: v for k, v in sim.items() if k in WORLD_PARAMETERS})
