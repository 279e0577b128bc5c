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
The simulated world of one run, stepped in control periods of whole nanoseconds (no rclpy).

It owns the physics, the camera and the odometry, holds the torque command between
messages (zero-order hold; zero torque once no valid command came for ``torque_timeout``)
and ends the run at ``duration``. The node publishes what :meth:`Simulation.sensors`
returns; the timing mode (realtime timer or :class:`sim_node.lockstep.Lockstep`) decides
when :meth:`Simulation.step` runs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from visionpf_ros.core.geometry.camera import line_features

from .config import SimConfig
from .ground_truth import PathError, PathTracker
from .odometry import OdometrySample, WheelOdometry
from .physics import DiffDrivePhysics
from .render import FloorRenderer


@dataclass(frozen=True)
class Sensors:
    """What is due at sim time ``t_ns``: the true pose always, the rest when due."""

    t_ns: int
    pose: tuple[float, float, float]  # true x [m], y [m], yaw [rad] in the world
    odometry: Optional[OdometrySample]  # every odom_period (with the true pose)
    image: Optional[np.ndarray]  # every image_period
    features: Optional[tuple[float, float]]  # the true (rho, theta), with the image
    # with the odometry: (signed cross-track [m], heading error [rad], arc length s [m]);
    # NaN cross-track and heading past an open end of the tape (path_flag says which)
    path_error: Optional[tuple[float, float, float]] = None
    path_flag: str = ""  # "" on the tape, "past_end" or "before_start"


class Simulation:
    """Robot, camera and odometry of one run (see the module docstring)."""

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        s = config.start
        self.physics = DiffDrivePhysics(config.physics, s.x, s.y, s.yaw, s.speed, 0.0)
        self.renderer = FloorRenderer(config.intrinsics, config.mount, config.line,
                                      config.appearance, config.encoding, path=config.path,
                                      extrinsics=config.extrinsics, world=config.world)
        tapes = [(config.line, config.path)]
        if config.world is not None:
            tapes += [(t.line, t.path) for t in config.world.tapes[1:]]
        self.tracker = PathTracker(tapes)
        self.odometry = WheelOdometry(config.physics.robot, config.odom_wheel_speed_noise,
                                      config.seed)
        self.t_ns = 0  # sim time of the start of the current control period
        self.finished = False
        self._command = (0.0, 0.0)
        self._command_ns: Optional[int] = None  # sim time of the last valid command
        self._stale = True

    def reconfigure(self, config: SimConfig) -> None:
        """Take the live parameters of ``config`` (a config of the same run)."""
        self.config = config
        self.physics.set_params(config.physics)
        self.odometry.wheel_speed_noise = config.odom_wheel_speed_noise

    def command(self, torques: Sequence[float]) -> bool:
        """
        Hold ``[tau_left, tau_right]`` [N m] from the current sim time on.

        False (and the last valid command stays) unless it is two finite numbers.
        """
        if len(torques) != 2 or not all(math.isfinite(x) for x in torques):
            return False
        self._command = (float(torques[0]), float(torques[1]))
        self._command_ns = self.t_ns
        return True

    def sensors(self) -> Sensors:
        """Return the readings due at the current sim time (draws odometry and image noise)."""
        t, timing = self.t_ns, self.config.timing
        x, y, yaw, v, w = self.physics.state
        odometry = error = None
        flag = ""
        if t % timing.odom_ns == 0:
            odometry = self.odometry.update(t, *self.physics.wheel_speeds)
            truth = self.track(x, y, yaw)
            error, flag = truth.as_tuple(), truth.flag
        if t % timing.image_ns:
            return Sensors(t, (x, y, yaw), odometry, None, None, error, flag)
        return Sensors(t, (x, y, yaw), odometry, self.renderer.render(x, y, yaw, v, w),
                       self.true_features(x, y, yaw), error, flag)

    def true_features(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """Return the true (rho, theta) of the camera: the tangent at the nearest path point."""
        cfg = self.config
        if cfg.path is None:
            return line_features(x, y, yaw, cfg.line, cfg.truth_mount)
        rho, theta, _, _ = cfg.path.features(x, y, yaw, cfg.truth_mount)
        return rho, theta

    def track(self, x: float, y: float, yaw: float) -> PathError:
        """
        Return the error of the robot's centre to the tape it follows (``sim_node.ground_truth``).

        Cross-track: signed distance to the followed tape's point, positive when the tape lies
        to the left; heading error: the tape's tangent heading there minus the yaw; s: that
        point's arc length (for the line, along its direction from its reference point).
        Call once per odometry period, in time order (it follows the robot).
        """
        return self.tracker.error(x, y, yaw)

    def path_error(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """(cross-track [m], heading error [rad], s [m]) of :meth:`track`."""
        return self.track(x, y, yaw).as_tuple()

    def step(self) -> bool:
        """
        Integrate [t, t + control_period) with the held torque.

        Zero torque once no valid command came for more than torque_timeout; True when the
        command has just gone stale.
        """
        timing = self.config.timing
        stale = self._command_ns is None or self.t_ns - self._command_ns > timing.torque_timeout_ns
        went_stale = stale and not self._stale
        self._stale = stale
        self.physics.set_torques(*((0.0, 0.0) if stale else self._command))
        self.physics.step(self.config.steps_per_period)
        self.t_ns += timing.control_ns
        return went_stale

    def reached_end(self) -> bool:
        """Tell (once) that the sim time reached ``duration`` (> 0); ``finished`` from then on."""
        timing = self.config.timing
        if self.finished or timing.duration <= 0.0 or self.t_ns < timing.duration_ns:
            return False
        self.finished = True
        return True
