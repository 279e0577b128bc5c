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
Wheel odometry as wheel encoders would give it (no rclpy).

Each wheel's angular speed gets seeded Gaussian noise (std ``wheel_speed_noise`` [rad/s],
independent per wheel), the twist follows from the wheel kinematics
(``visionpf_ros.core.control.robot.twist_from_wheel_speeds``) and the pose is dead reckoning of
that twist, held over each odometry interval (``core.control.robot.unicycle_step``, the exact arc
of a constant twist), in frame ``odom`` whose origin is the start pose. The twist variance
is the noise's, carried through the same kinematics.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from visionpf_ros.core.control.robot import RobotParams, twist_from_wheel_speeds, unicycle_step
from visionpf_ros.core.validation import require_non_negative

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class OdometrySample:
    """One odometry reading: pose in frame odom [m, m, rad] and body twist [m/s, rad/s]."""

    x: float
    y: float
    yaw: float
    v: float
    w: float


class WheelOdometry:
    """Noisy wheel speeds in, twist and dead-reckoned pose out (see the module docstring)."""

    def __init__(self, robot: RobotParams, wheel_speed_noise: float = 0.0, seed: int = 0) -> None:
        self.robot = robot
        self.wheel_speed_noise = wheel_speed_noise
        self._rng = np.random.default_rng(seed)
        self._pose = (0.0, 0.0, 0.0)
        self._last_ns: Optional[int] = None

    @property
    def wheel_speed_noise(self) -> float:
        """Std [rad/s] of the noise on each wheel speed; may change between readings."""
        return self._noise

    @wheel_speed_noise.setter
    def wheel_speed_noise(self, sigma: float) -> None:
        require_non_negative(wheel_speed_noise=sigma)
        self._noise = sigma

    def update(self, t_ns: int, omega_left: float, omega_right: float) -> OdometrySample:
        """
        Return the reading at sim time ``t_ns`` [ns] from the true wheel speeds [rad/s].

        The pose integrates the twist of this reading over the interval since the previous
        reading.
        """
        sigma = self._noise
        if sigma > 0.0:
            noise = self._rng.normal(0.0, sigma, 2)
            omega_left += float(noise[0])
            omega_right += float(noise[1])
        v, w = twist_from_wheel_speeds(omega_left, omega_right, self.robot)
        if self._last_ns is not None:
            self._pose = unicycle_step(*self._pose, v, w, (t_ns - self._last_ns) / NS_PER_S)
        self._last_ns = t_ns
        return OdometrySample(*self._pose, v, w)

    @property
    def twist_variance(self) -> tuple[float, float]:
        """
        (var(v) [m^2/s^2], var(w) [rad^2/s^2]) of the twist.

        The sum over the two (independent) wheels of the squared response of the kinematics
        to one wheel's noise std.
        """
        sigma = self._noise
        left = twist_from_wheel_speeds(sigma, 0.0, self.robot)
        right = twist_from_wheel_speeds(0.0, sigma, self.robot)
        return left[0] ** 2 + right[0] ** 2, left[1] ** 2 + right[1] ** 2
