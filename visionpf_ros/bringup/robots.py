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
The robots of a world file, for the bring-up, the launch file and the experiment.

A world file (docs/worlds.md) that lists several robots makes one simulator simulate all of
them (``sim_node.fleet``) and every robot's nodes (detector, controller, visualizer, recorder)
run in the robot's namespace (``/robot1``): the simulator publishes ``/robot1/camera/...`` and
subscribes ``/robot1/wheel_torques``; the clock is the one ``/clock``. Only the robots' names
are read here (the simulator checks the whole file before anything starts); a world with one
robot runs as today, its nodes in the root namespace.
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Sequence

import yaml

from visionpf_ros.bringup import params as paramfile

WORLD_PARAMETER = "world_file"  # sim_node's parameter naming the world file
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")  # a ROS namespace token


class RobotsError(ValueError):
    """The world file's robots cannot be namespaces (one line naming the file and key)."""


def world_robots(world_file: str | os.PathLike[str]) -> tuple[str, ...]:
    """Return the names of a world's robots when it lists several (a fleet), else ()."""
    if not world_file:
        return ()
    path = Path(world_file)
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise RobotsError(f"{path}: cannot read the world file: {exc}") from None
    robots = document.get("robots", []) if isinstance(document, dict) else []
    if not isinstance(robots, list):
        raise RobotsError(f"{path}: robots: must be a list, got {type(robots).__name__}")
    names = []
    for i, robot in enumerate(robots):
        name = robot.get("name") if isinstance(robot, dict) else None
        if not isinstance(name, str) or not NAME.match(name):
            raise RobotsError(f"{path}: robots[{i}].name: must be a namespace name (letters, "
                              f"digits, _), got {name!r}")
        if name in names:
            raise RobotsError(f"{path}: robots[{i}].name: {name!r} is used twice")
        names.append(name)
    return tuple(names) if len(names) > 1 else ()


def tree_robots(tree: paramfile.ParameterTree) -> tuple[str, ...]:
    """Return the fleet of a parameter tree: the robots of sim_node's world file, or ()."""
    return world_robots(paramfile.node_parameters(tree, "sim_node").get(WORLD_PARAMETER, ""))


def files_tree(params_files: Sequence[str | os.PathLike[str]]) -> paramfile.ParameterTree:
    """Return the sections of parameter files merged (a later file's values win)."""
    if isinstance(params_files, (str, os.PathLike)):
        params_files = [params_files]
    tree: paramfile.ParameterTree = {}
    for file in params_files:
        for section, values in paramfile.load_parameter_file(file).items():
            tree[section] = {**tree.get(section, {}), **values}
    return tree


def robot_bag_dir(bag_dir: str, robot: str) -> str:
    """Return a fleet robot's bag folder: ``<bag_dir>/<robot>`` (bag_dir "": bags/<robot>)."""
    return str(Path(bag_dir or "bags") / robot)


def node_key(robot: str, node: str) -> str:
    """Return the key of a robot's node in a system's nodes: ``robot1/controller``."""
    return f"{robot}/{node}" if robot else node
