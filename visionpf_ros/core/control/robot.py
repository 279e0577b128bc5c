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
Differential-drive robot: parameters, unicycle kinematics, wheel-torque mappings.

The mappings are eq. 5-6.

Left wheel at body y = +l, right wheel at y = -l, each pushing along the body x axis
with force tau / r. Hence, counter-clockwise positive (REP-103):

    F     = (tau_L + tau_R) / r          (forward force)      v_dot = F / m
    Gamma = l (tau_R - tau_L) / r        (yaw moment)         w_dot = Gamma / I
    u_com = tau_L + tau_R,  u_dif = tau_R - tau_L
    v_dot = u_com / p2,  w_dot = u_dif / p1,  p1 = r I / l,  p2 = m r

The paper's eq. 6 writes p1 in both lines and u_dif = tau_1 - tau_2 with tau_1 the left
wheel, which is clockwise-positive; see docs/conventions.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..validation import require_finite, require_positive


@dataclass(frozen=True)
class RobotParams:
    mass: float = 10.0          # m [kg]
    inertia: float = 1.0        # I [kg m^2], yaw inertia about the centre of mass
    half_track: float = 0.5     # l [m], half the distance between the wheels
    wheel_radius: float = 0.25  # r [m]

    def __post_init__(self) -> None:
        require_positive(mass=self.mass, inertia=self.inertia, half_track=self.half_track,
                         wheel_radius=self.wheel_radius)

    @property
    def p1(self) -> float:
        """p1 = r I / l [kg m^2 / 1]: w_dot = u_dif / p1."""
        return self.wheel_radius * self.inertia / self.half_track

    @property
    def p2(self) -> float:
        """p2 = m r [kg m]: v_dot = u_com / p2."""
        return self.mass * self.wheel_radius

    @classmethod
    def from_p(cls, p1: float, p2: float, half_track: float, wheel_radius: float) -> "RobotParams":
        """Mass and inertia that give the lumped parameters p1, p2 for this geometry."""
        require_positive(p1=p1, p2=p2)
        return cls(p2 / wheel_radius, p1 * half_track / wheel_radius, half_track, wheel_radius)


def commands_from_torques(tau_left: float, tau_right: float) -> tuple[float, float]:
    """(u_com, u_dif) [N m] from wheel torques."""
    return tau_left + tau_right, tau_right - tau_left


def torques_from_commands(u_com: float, u_dif: float) -> tuple[float, float]:
    """(tau_left, tau_right) [N m] from (u_com, u_dif)."""
    return 0.5 * (u_com - u_dif), 0.5 * (u_com + u_dif)


def accelerations_from_commands(u_com: float, u_dif: float,
                                params: RobotParams) -> tuple[float, float]:
    """(v_dot [m/s^2], w_dot [rad/s^2]) from (u_com, u_dif): eq. 6."""
    return u_com / params.p2, u_dif / params.p1


def commands_from_accelerations(v_dot: float, w_dot: float,
                                params: RobotParams) -> tuple[float, float]:
    """Inverse of :func:`accelerations_from_commands`: (u_com, u_dif) [N m]."""
    return params.p2 * v_dot, params.p1 * w_dot


def force_moment_from_torques(tau_left: float, tau_right: float,
                              params: RobotParams) -> tuple[float, float]:
    """(F [N], Gamma [N m]) applied to the body by the wheel torques."""
    u_com, u_dif = commands_from_torques(tau_left, tau_right)
    return u_com / params.wheel_radius, params.half_track * u_dif / params.wheel_radius


def torques_from_force_moment(force: float, moment: float,
                              params: RobotParams) -> tuple[float, float]:
    """Inverse of :func:`force_moment_from_torques`."""
    return torques_from_commands(*commands_from_force_moment(force, moment, params))


def commands_from_force_moment(force: float, moment: float,
                               params: RobotParams) -> tuple[float, float]:
    """(u_com, u_dif) [N m] that apply the force F [N] and the yaw moment Gamma [N m]."""
    return force * params.wheel_radius, moment * params.wheel_radius / params.half_track


def saturate_torques(u_com: float, u_dif: float, limit: float) -> tuple[float, float, bool]:
    """
    Wheel torques within [-limit, limit], keeping the steering part first.

    u_dif is clipped to what two saturated wheels can give (2 limit); u_com then gets the
    authority that is left, |u_com| <= 2 limit - |u_dif|. Returns (tau_L, tau_R, saturated).
    """
    require_finite(u_com=u_com, u_dif=u_dif)
    require_positive(limit=limit)
    dif = min(max(u_dif, -2.0 * limit), 2.0 * limit)
    room = 2.0 * limit - abs(dif)
    com = min(max(u_com, -room), room)
    tau_left, tau_right = torques_from_commands(com, dif)
    return tau_left, tau_right, (dif != u_dif or com != u_com)


def arc_chord(w: float, dt: float) -> tuple[float, float]:
    """
    Half turn and sinc factor (half, sinc) of a constant-twist arc.

    Over dt [s] at (v, w) the robot moves along the chord of length v dt sinc(half), along
    its heading turned by half = w dt / 2.

    The series below |half| = 1e-4 avoids the cancellation of sin(half) / half (and the
    division by zero at w = 0).
    """
    half = 0.5 * w * dt
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    return half, sinc


def unicycle_step(x: float, y: float, yaw: float, v: float, w: float,
                  dt: float) -> tuple[float, float, float]:
    """
    Exact pose after dt [s] at constant twist (v, w), along the chord of :func:`arc_chord`.

    REP-103: x_dot = v cos(yaw), y_dot = v sin(yaw), yaw_dot = w.
    """
    half, sinc = arc_chord(w, dt)
    chord = v * dt * sinc
    return (x + chord * math.cos(yaw + half), y + chord * math.sin(yaw + half), yaw + w * dt)


# ---- wheels: traction forces and rolling kinematics (the simulator and its odometry) -----
def wheel_forces(tau_left: float, tau_right: float, params: RobotParams) -> tuple[float, float]:
    """
    Traction force [N] of each wheel along the body x axis: tau / r.

    The left wheel pushes at y = +l, the right one at y = -l; their resultant is
    :func:`force_moment_from_torques`.
    """
    return tau_left / params.wheel_radius, tau_right / params.wheel_radius


def wheel_speeds_from_twist(v: float, w: float, params: RobotParams) -> tuple[float, float]:
    """
    Wheel angular speeds (omega_L, omega_R) [rad/s] for the body twist (v, w).

    Wheels rolling without slip: omega = (v -/+ l w) / r, with v [m/s] and w [rad/s].
    """
    return ((v - params.half_track * w) / params.wheel_radius,
            (v + params.half_track * w) / params.wheel_radius)


def twist_from_wheel_speeds(omega_left: float, omega_right: float,
                            params: RobotParams) -> tuple[float, float]:
    """
    Body twist (v [m/s], w [rad/s]) from the wheel angular speeds [rad/s].

    The inverse of :func:`wheel_speeds_from_twist`: v = r (omega_R + omega_L) / 2,
    w = r (omega_R - omega_L) / (2 l).
    """
    return (params.wheel_radius * (omega_right + omega_left) / 2.0,
            params.wheel_radius * (omega_right - omega_left) / (2.0 * params.half_track))
