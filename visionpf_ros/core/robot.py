"""Differential-drive robot parameters and the wheel-torque mappings (eq. 5-6).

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

from dataclasses import dataclass

from .validation import require_finite, require_positive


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


def force_moment_from_torques(tau_left: float, tau_right: float,
                              params: RobotParams) -> tuple[float, float]:
    """(F [N], Gamma [N m]) applied to the body by the wheel torques."""
    u_com, u_dif = commands_from_torques(tau_left, tau_right)
    return u_com / params.wheel_radius, params.half_track * u_dif / params.wheel_radius


def torques_from_force_moment(force: float, moment: float,
                              params: RobotParams) -> tuple[float, float]:
    """Inverse of :func:`force_moment_from_torques`."""
    u_com = force * params.wheel_radius
    u_dif = moment * params.wheel_radius / params.half_track
    return torques_from_commands(u_com, u_dif)


def saturate_torques(u_com: float, u_dif: float, limit: float) -> tuple[float, float, bool]:
    """Wheel torques within [-limit, limit], keeping the steering part first.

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
