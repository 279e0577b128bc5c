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
What one control period of the simulator does, without ROS: the :class:`LockstepHost`.

:class:`SimHost` runs the steps of docs/interfaces.md on the :class:`Simulation` (sensors,
clock, integration, the end of the run), sends what is due through its outputs (the node's
publishers, ``sim_node.messages.SensorOutputs``), counts the lockstep waits
(``LockstepHealth``) and says what happens through ``warn(kind, text)`` and ``info(text)``.
The node gives it messages and timers; the lockstep protocol (``sim_node.lockstep``) and the
wall-clock tick of the real-time mode call it.
"""
from __future__ import annotations

from typing import Callable, Optional, Protocol

from visionpf_ros.core.monitoring.health import LockstepHealth

from .config import NS_PER_S
from .lockstep import Lockstep, Phase
from .simulation import Sensors, Simulation


class Outputs(Protocol):
    """Where the simulator's readings go (the node's publishers)."""

    def sensors(self, sensors: Sensors) -> bool:
        """Publish what is due; True if an image went out."""

    def clock(self, t_ns: int) -> None:
        """Publish /clock = ``t_ns``."""


class SimHost:
    """The simulator's steps (see the module); ``lockstep`` is set in lockstep mode."""

    def __init__(self, sim: Simulation, outputs: Outputs, health: LockstepHealth,
                 warn: Callable[[str, str], None], info: Callable[[str], None]) -> None:
        self.sim = sim
        self.outputs = outputs
        self.health = health
        self._warn = warn
        self._info = info
        self.lockstep: Optional[Lockstep] = None
        self.on_finished: list[Callable[[], None]] = []  # the run reached its duration

    @property
    def sim_time_ns(self) -> int:
        """Return the sim time t of the current period [ns]."""
        return self.sim.t_ns

    def realtime_tick(self) -> None:
        """One control period paced by the wall clock: torques arriving later act next period."""
        if not self.finish_if_due():
            self.publish_sensors()
            self.publish_clock()
            self.integrate()

    def finish_if_due(self) -> bool:
        """Tell whether the run is over; the first time, publish the final sensors."""
        if self.sim.reached_end():
            for callback in self.on_finished:
                callback()
            self.publish_sensors()  # the final state, stamped t = duration
            x, y, yaw, v, w = self.sim.physics.state
            self._info(f"sim finished at t = {self.sim_time_ns / NS_PER_S:.3f} s: pose "
                       f"({x:.3f}, {y:.3f}, {yaw:.3f}), v = {v:.3f} m/s, w = {w:.3f} rad/s")
        return self.sim.finished

    def integrate(self) -> None:
        """Integrate one period under the held torque."""
        self.health.wait_ends()
        if self.sim.step():
            self._warn("zero torque", f"no valid /wheel_torques for "
                       f"{self.sim.config.timing.torque_timeout} s (sim time): motors at zero "
                       "torque")

    def publish_clock(self) -> None:
        """Publish /clock = t; in lockstep the wait for a torque begins (none at t = 0)."""
        self.health.wait_ends()
        self.outputs.clock(self.sim_time_ns)
        if self.lockstep is not None and self.lockstep.phase is not Phase.STARTUP \
                and self.sim_time_ns > 0:
            self.health.wait_begins("torque")

    def publish_sensors(self) -> bool:
        """Publish what is due at the sim time; True if an image was published."""
        image = self.outputs.sensors(self.sim.sensors())
        if image and self.lockstep is not None and self.lockstep.wait_for_features:
            self.health.wait_begins("features")
        return image

    def timed_out(self, phase: Phase) -> None:
        """Count a lockstep wait that gave up, and say so."""
        self.health.timed_out()
        t, timeout = self.sim_time_ns / NS_PER_S, self.lockstep.timeout
        if phase is Phase.FEATURES:
            self._warn("features", f"lockstep: no /line_features stamped {t:.3f} s within "
                       f"{timeout} s; going on")
        else:
            self._warn("torque", f"lockstep: no /wheel_torques after /clock {t:.3f} s within "
                       f"{timeout} s; holding the last torque")
