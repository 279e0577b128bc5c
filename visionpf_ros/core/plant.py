"""ROS-free reference plant for tests: unicycle kinematics (eq. 1, REP-103 signs) with
the eq. 5/6 dynamics, integrated with classical RK4.

State s = [x, y, yaw, v, w]:  x_dot = v cos(yaw), y_dot = v sin(yaw), yaw_dot = w,
v_dot = u_com / p2, w_dot = u_dif / p1 (the paper's eq. 1 writes y_dot = -v sin(yaw),
which contradicts its own no-slip constraint).
"""
from __future__ import annotations

import math

import numpy as np

from .robot import RobotParams, commands_from_torques
from .validation import require_finite, require_positive


class ReferencePlant:
    def __init__(self, params: RobotParams) -> None:
        self.params = params

    def derivatives(self, state: np.ndarray, tau_left: float, tau_right: float) -> np.ndarray:
        _, _, yaw, v, w = state
        u_com, u_dif = commands_from_torques(tau_left, tau_right)
        return np.array([v * math.cos(yaw), v * math.sin(yaw), w,
                         u_com / self.params.p2, u_dif / self.params.p1])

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


def unicycle_step(x: float, y: float, yaw: float, v: float, w: float,
                  dt: float) -> tuple[float, float, float]:
    """Exact pose after dt [s] at constant twist (v, w): the chord of the arc, of length
    v dt sinc(w dt / 2), along the mid-way heading (no cancellation for small w)."""
    half = 0.5 * w * dt
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    chord = v * dt * sinc
    return (x + chord * math.cos(yaw + half), y + chord * math.sin(yaw + half), yaw + w * dt)
