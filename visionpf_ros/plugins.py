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
What visionpf_ros uses without importing it: the simulator's node and its closed loop.

The simulator (``sim_node``) is no robot software, so nothing in visionpf_ros imports it; yet
the bring-up starts its node and the sweep's ``core`` fidelity runs its closed loop. Both are
plug-ins of the Python entry-point group ``visionpf_ros.plugins`` that setup.py declares
(``PLUGINS``) and every install writes: ``pip install .`` (the wheel's ``entry_points.txt``),
``colcon build`` (the egg-info), ``./run.sh`` (a ``visionpf_ros_source-<version>.dist-info``
in its venv, for the source tree). A third one reads the simulator's world files (the
experiment's ``--world``, the sweep's ``world`` factor). A system without the simulator (a
real robot) needs none of them.
"""
from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any, Callable, Mapping, Protocol

from visionpf_ros.core.run_metrics import RunTrace

GROUP = "visionpf_ros.plugins"
CLOSED_LOOP = "closed_loop"  # the sweep's core fidelity: a ClosedLoop
SIM_NODE = "sim_node"        # the simulator node's module: SimNode and main()
WORLD = "world"              # the simulator's world files: load_world() and WorldError


class ClosedLoop(Protocol):
    """The closed loop without DDS (the sweep's ``core`` fidelity, docs/sweep.md)."""

    def run(self, sim: Mapping[str, Any], detector: Mapping[str, Any],
            controller: Mapping[str, Any], wall_timeout: float | None = None,
            should_stop: Callable[[], bool] = ...) -> RunTrace:
        """Run ``sim['duration']`` sim seconds from the three nodes' parameter values."""

    def validate(self, sim: Mapping[str, Any], detector: Mapping[str, Any],
                 controller: Mapping[str, Any]) -> None:
        """Check the parameters as the nodes would (ValueError naming the parameter)."""


class PluginError(LookupError):
    """A plug-in is not installed (its message is the one line to show)."""


def load(name: str) -> Any:
    """Return the object the installed plug-in ``name`` of :data:`GROUP` names."""
    found = entry_points(group=GROUP, name=name)
    if not found:
        raise PluginError(
            f"plug-in {name!r} ({GROUP}) is not installed: install visionpf_ros "
            "(pip install ., colcon build) or run it through ./run.sh")
    return next(iter(found)).load()


def closed_loop() -> ClosedLoop:
    """Return the installed closed-loop harness (the simulator's)."""
    return load(CLOSED_LOOP)


def world_files() -> Any:
    """
    Return the simulator's world-file module (docs/worlds.md).

    Its ``load_world(file)`` reads and checks a world file and raises ``WorldError`` (a
    ValueError whose message is the one line to show) when it cannot be used; the world's
    ``params_file`` and ``robots`` are what the tools read.
    """
    return load(WORLD)
