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
Several robots in one world: one :class:`Simulation` each, one time base, one ``/clock``.

A world file that lists more than one robot (``sim_node.world``) makes the simulator a fleet:
each robot has its own physics, camera, odometry and torque hold, started at its own pose, and
its topics in its own namespace (``/robot1/camera/image_raw``, ``/robot1/wheel_torques``...);
the clock is one (``/clock``). :class:`Fleet` steps them together and looks to
:class:`sim_node.host.SimHost` like one simulation; :class:`FleetOutputs` publishes for every
robot; :class:`FleetGate` tells the lockstep protocol when *every* robot's features (and
torques) of the period have arrived. The robots do not see or touch each other (independent
physics; the camera draws the floor and the tapes).
"""
from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Mapping, Sequence

from rosgraph_msgs.msg import Clock as ClockMsg

from visionpf_ros import topics
from visionpf_ros.nodes.messages import subscribe_fields

from .config import SimConfig, StartState
from .messages import SensorOutputs, stamp
from .simulation import Sensors, Simulation


def fleet_robots(config: SimConfig) -> tuple:
    """Return the world's robots when there are several (a fleet), else ()."""
    world = getattr(config, "world", None)
    robots = tuple(getattr(world, "robots", ()) or ())
    return robots if len(robots) > 1 else ()


class Fleet:
    """Every robot's simulation, stepped on one time base (see the module docstring)."""

    def __init__(self, config: SimConfig, robots: Sequence[Any]) -> None:
        self.names = tuple(r.name for r in robots)
        # each robot its own start and its own noise draws (seed + its index)
        self.sims = {r.name: Simulation(dataclasses.replace(
            config, start=StartState(r.x, r.y, r.yaw, config.start.speed), seed=config.seed + i))
            for i, r in enumerate(robots)}
        self._first = self.sims[self.names[0]]

    # what SimHost and the node read of a Simulation: the first robot's (one time base)
    @property
    def config(self) -> SimConfig:
        return self._first.config

    @property
    def t_ns(self) -> int:
        return self._first.t_ns

    @property
    def finished(self) -> bool:
        return self._first.finished

    @property
    def physics(self) -> Any:
        return self._first.physics

    @property
    def odometry(self) -> Any:
        return self._first.odometry

    def reconfigure(self, config: SimConfig) -> None:
        for sim in self.sims.values():
            sim.reconfigure(dataclasses.replace(config, start=sim.config.start,
                                                seed=sim.config.seed))

    def command(self, name: str, torques: Sequence[float]) -> bool:
        """Hold robot ``name``'s torques (False if they are not two finite numbers)."""
        return self.sims[name].command(torques)

    def sensors(self) -> tuple[tuple[str, Sensors], ...]:
        """Return every robot's readings due at the current sim time."""
        return tuple((name, sim.sensors()) for name, sim in self.sims.items())

    def step(self) -> bool:
        """Integrate every robot over one period; True if a robot's command went stale."""
        stale = [sim.step() for sim in self.sims.values()]
        return any(stale)

    def reached_end(self) -> bool:
        ends = [sim.reached_end() for sim in self.sims.values()]
        return ends[0]

    def poses(self) -> Mapping[str, tuple[float, ...]]:
        """Return every robot's true state (x, y, yaw, v, w)."""
        return {name: tuple(sim.physics.state) for name, sim in self.sims.items()}


class _EveryRobotsMessages:
    """The one call the node makes on its outputs' messages, for every robot."""

    def __init__(self, outputs: Iterable[SensorOutputs]) -> None:
        self._outputs = tuple(outputs)

    def set_twist_variance(self, var_v: float, var_w: float) -> None:
        for out in self._outputs:
            out.messages.set_twist_variance(var_v, var_w)


class FleetOutputs:
    """Every robot's publishers in its namespace, and the one ``/clock``."""

    def __init__(self, node: Any, config: SimConfig, names: Sequence[str], qos: Any,
                 gate: "FleetGate") -> None:
        self.robots = {name: SensorOutputs(node, config, qos, namespace=name) for name in names}
        self._clock = node.create_publisher(ClockMsg, topics.CLOCK, qos)
        self._clock_msg = ClockMsg()
        self.messages = _EveryRobotsMessages(self.robots.values())
        self._gate = gate

    def subscribers(self, topic: str) -> int:
        """Return the subscriptions of ``topic``: of /clock, or the fewest of any robot's."""
        if topic == topics.CLOCK:
            return self._clock.get_subscription_count()
        return min(out.subscribers(topic) for out in self.robots.values())

    def clock(self, t_ns: int) -> None:
        """Publish /clock = ``t_ns``: every robot's torque of this period is awaited anew."""
        self._gate.torques_awaited()
        self._clock_msg.clock = stamp(t_ns)
        self._clock.publish(self._clock_msg)

    def sensors(self, readings: Sequence[tuple[str, Sensors]]) -> bool:
        """Publish every robot's readings; True if an image went out."""
        images = [self.robots[name].sensors(s) for name, s in readings]
        return any(images)


class FleetGate:
    """Tell when every robot has answered the period (its features, its torque)."""

    def __init__(self, names: Sequence[str]) -> None:
        self.names = frozenset(names)
        self._torques: set[str] = set()
        self._features: dict[str, int] = {}

    def torques_awaited(self) -> None:
        self._torques.clear()

    def torque(self, name: str) -> bool:
        """Take robot ``name``'s torque; True once every robot's of this period came."""
        self._torques.add(name)
        if self._torques >= self.names:
            self._torques.clear()
            return True
        return False

    def features(self, name: str, stamp_ns: int) -> bool:
        """Take robot ``name``'s features stamped ``stamp_ns``; True once every robot's came."""
        self._features[name] = stamp_ns
        if set(self._features) >= self.names and \
                all(v == stamp_ns for v in self._features.values()):
            self._features.clear()
            return True
        return False


def robot_topic(name: str, topic: str) -> str:
    """Return a robot's topic: ``topic`` in namespace ``/name``."""
    return topics.absolute(topic, "/" + name.strip("/"))


def startup_text(values: Mapping[str, Any], config: SimConfig, robots: Sequence[Any]) -> str:
    """Return the simulator's start-up log line (its mode, start, tape, camera, robots)."""
    path = ("line y = {line_a} x + {line_b} (direction {line_direction})"
            if config.path is None else
            f"path {{path_type}} of {config.path.length:.2f} m "
            f"({'closed' if config.path.closed else 'open'})")
    start = ("start ({start_x}, {start_y}) yaw {start_yaw}" if not robots else
             f"{len(robots)} robots ({', '.join(r.name for r in robots)}), one /clock")
    text = ("sim_node: {timing_mode} mode, " + start + ", " + path + ", camera "
            "{image_width}x{image_height} {encoding} at h = {camera_height} m")
    return text.format(**values)


def subscribe_each(node: Any, names: Sequence[str], msg_type: type, topic: str,
                   callback: Any, qos: Any) -> dict[str, Any]:
    """
    Subscribe every robot's ``topic`` (name "": the node's namespace): callback(fields, name).

    ``fields``: what ``recording.cdr_fields`` reads of ``msg_type`` (a raw take read from its
    CDR bytes, ``nodes.messages.subscribe_fields``).
    """
    return {n: subscribe_fields(node, msg_type, robot_topic(n, topic) if n else topic,
                                lambda fields, n=n: callback(fields, n), qos) for n in names}


def simulated_robots(node: Any, config: SimConfig, qos: Any) -> tuple:
    """
    Return (simulation, gate, outputs, robot names) of the node's world.

    One robot: a :class:`Simulation`, no gate, its outputs in the node's namespace, names
    ("",). Several (a world's robots): the :class:`Fleet`, its gate and outputs, their names.
    """
    robots = fleet_robots(config)
    if not robots:
        return (Simulation(config), None,
                SensorOutputs(node, config, qos), ("",))
    fleet = Fleet(config, robots)
    gate = FleetGate(fleet.names)
    return fleet, gate, FleetOutputs(node, config, fleet.names, qos, gate), fleet.names
