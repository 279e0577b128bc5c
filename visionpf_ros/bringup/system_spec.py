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
The system, written once: which nodes, their executables and classes, parameters, remaps, order.

Every place that starts nodes reads :data:`SYSTEM`: ``launch/paper.launch.py`` (ROS install),
the bring-up (``visionpf_ros.bringup.system``, in one process or one process per node), the
experiment (through the bring-up), the sweep's ``ros`` fidelity (``sweep/ros_loop.py``) and its
``core`` fidelity and sweep files (:attr:`SystemSpec.closed_loop`: the nodes whose parameters
one closed-loop run reads, in the order the ``closed_loop`` plug-in takes them).

Plain data, no rclpy and no node imports: the launch file imports it on any ROS install.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from visionpf_ros import topics


@dataclass(frozen=True)
class NodeSpec:
    """
    One node: name = executable (``lib/visionpf_ros/<name>``) = section of the parameter file.

    Its class ``class_name`` and its ``main()`` live in ``module``, or, for a node that is no
    robot software (the simulator), in the module the plug-in ``plugin`` names
    (``visionpf_ros.plugins``).
    """

    name: str
    class_name: str
    module: str = ""
    plugin: str = ""
    managed: bool = False       # a lifecycle node: configured, then activated, at start-up
    clock_source: bool = False  # publishes /clock itself: never use_sim_time
    switch: str = ""            # the launch argument that starts it ("": always started)

    @property
    def section(self) -> str:
        """Return the parameter file's section for this node (its name)."""
        return self.name


@dataclass(frozen=True)
class StartGate:
    """Hold node ``held``'s lockstep start until ``ready(node until)`` (both running)."""

    held: str
    until: str
    ready: Callable[[Any], bool]
    what: str  # for the warning when it is not ready in time


@dataclass(frozen=True)
class SystemSpec:
    nodes: tuple[NodeSpec, ...]                  # in start order
    remaps: Mapping[str, str]                    # launch argument -> topic, in every node
    start_gates: tuple[StartGate, ...] = ()
    closed_loop: tuple[str, ...] = ()            # one closed-loop run's nodes, plug-in order
    by_name: Mapping[str, NodeSpec] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "by_name", {n.name: n for n in self.nodes})

    @property
    def names(self) -> tuple[str, ...]:
        """Return every node's name, in start order."""
        return tuple(self.by_name)

    def node(self, name: str) -> NodeSpec:
        """Return the node ``name`` (ValueError naming the known ones)."""
        try:
            return self.by_name[name]
        except KeyError:
            raise ValueError(f"unknown node {name!r}; known: {list(self.by_name)}") from None


def _recorder_matched(recorder: Any) -> bool:
    return not recorder.unmatched_publishers()


SYSTEM = SystemSpec(
    nodes=(
        NodeSpec("sim_node", "SimNode", plugin="sim_node", clock_source=True, switch="sim"),
        NodeSpec("line_detector", "LineDetectorNode", "visionpf_ros.nodes.line_detector"),
        NodeSpec("controller", "ControllerNode", "visionpf_ros.nodes.controller", managed=True),
        NodeSpec("visualizer", "VisualizerNode", "visionpf_ros.nodes.visualizer",
                 switch="visualize"),
        NodeSpec("recorder", "RecorderNode", "visionpf_ros.nodes.recorder", switch="record"),
    ),
    remaps={
        "camera_topic": topics.IMAGE,
        "camera_info_topic": topics.CAMERA_INFO,
        "odom_topic": topics.ODOM,
        "torque_topic": topics.WHEEL_TORQUES,
    },
    # A recorded lockstep run starts once the recorder hears every publisher it records, so
    # the bag holds the run from t = 0 (the in-process bring-up; the launch file starts the
    # nodes as processes, in real time).
    start_gates=(StartGate("sim_node", "recorder", _recorder_matched,
                           "recorder (unmatched publishers)"),),
    closed_loop=("sim_node", "line_detector", "controller"),
)
