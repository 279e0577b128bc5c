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
ROS-free reference plant for tests, integrated with classical RK4.

Unicycle kinematics (eq. 1, REP-103 signs) with the eq. 5/6 dynamics.

State s = [x, y, yaw, v, w]:  x_dot = v cos(yaw), y_dot = v sin(yaw), yaw_dot = w,
v_dot = u_com / p2, w_dot = u_dif / p1 (the paper's eq. 1 writes y_dot = -v sin(yaw),
which contradicts its own no-slip constraint). The exact constant-twist pose is
``robot.unicycle_step``.
"""
from __future__ import annotations

import math

import numpy as np

from .robot import RobotParams, accelerations_from_commands, commands_from_torques
from ..validation import require_finite, require_positive


class ReferencePlant:
    """The robot's rigid-body model with wheel torques as inputs."""

    def __init__(self, params: RobotParams) -> None:
        self.params = params

    def derivatives(self, state: np.ndarray, tau_left: float, tau_right: float) -> np.ndarray:
        """d/dt [x, y, yaw, v, w] under the wheel torques."""
        _, _, yaw, v, w = state
        v_dot, w_dot = accelerations_from_commands(*commands_from_torques(tau_left, tau_right),
                                                   self.params)
        return np.array([v * math.cos(yaw), v * math.sin(yaw), w, v_dot, w_dot])

    def step(self, state: np.ndarray, tau_left: float, tau_right: float, dt: float) -> np.ndarray:
        """One RK4 step of length dt [s] with the torques held constant."""
        require_finite(tau_left=tau_left, tau_right=tau_right)
        require_positive(dt=dt)
        s = np.asarray(state, dtype=float)
        k1 = self.derivatives(s, tau_left, tau_right)
        k2 = self.derivatives(s + 0.5 * dt * k1, tau_left, tau_right)
        k3 = self.derivatives(s + 0.5 * dt * k2, tau_left, tau_right)
        k4 = self.derivatives(s + dt * k3, tau_left, tau_right)
        return s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
