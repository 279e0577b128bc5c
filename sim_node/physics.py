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
Top-down pymunk physics of the paper's differential-drive robot (no rclpy).

The robot is one rigid body of mass ``m`` and yaw inertia ``I`` in a pymunk space without
gravity. Each wheel pushes along the body x axis with its traction force at body
``y = +l`` (left) and ``y = -l`` (right) (``visionpf_ros.core.control.robot.wheel_forces``; their
resultant F, Gamma is ``force_moment_from_torques``, eq. 5-6). pymunk sums the two forces
at their points itself.

The wheels' no-slip (non-holonomic) constraint, zero lateral velocity at the axle (the
body centre), is held by a lateral impulse after every pymunk step. With a finite
``lateral_force_limit`` the impulse is capped at ``limit * dt`` (Coulomb-like side
friction), so the robot slides when the centripetal demand ``m v w`` exceeds it.
Torques are held between commands (zero-order hold) and saturated at ``torque_limit``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pymunk

from visionpf_ros.core.control.robot import RobotParams, wheel_forces, wheel_speeds_from_twist
from visionpf_ros.core.validation import require_finite, require_non_negative, require_positive


@dataclass(frozen=True)
class PhysicsParams:
    """The true robot and the simulator's motor and integration limits (SI units)."""

    robot: RobotParams = field(default_factory=RobotParams)  # m, I, l, r (fixed per run)
    torque_limit: float = 20.0  # [N m] per wheel, |tau| saturates here
    lateral_force_limit: float = 0.0  # [N] side friction; 0 = ideal no-slip
    physics_dt: float = 0.001  # [s] pymunk step (fixed per run)

    def __post_init__(self) -> None:
        require_positive(torque_limit=self.torque_limit, physics_dt=self.physics_dt)
        require_non_negative(lateral_force_limit=self.lateral_force_limit)


def _body_velocity(yaw: float, vx: float, vy: float) -> tuple[float, float]:
    """World velocity (vx, vy) in the body frame: (forward, lateral)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * vx + s * vy, -s * vx + c * vy


def _chipmunk(body: pymunk.Body, space: pymunk.Space) -> tuple:
    """
    (chipmunk library, cpBody, cpSpace) of a body alone in its space.

    Stepping the space with ``cpSpaceStep`` is what ``Space.step`` does when no shapes,
    constraints or callbacks are pending (none are ever added here).
    """
    from pymunk._chipmunk_cffi import lib

    return lib, body._body, space._space


class DiffDrivePhysics:
    """
    The pymunk robot.

    ``state`` is ``np.array([x, y, yaw, v, w])`` with ``v`` the forward speed of the centre
    along the body x axis [m/s] and ``w`` the yaw rate [rad/s].
    """

    def __init__(self, params: PhysicsParams = PhysicsParams(), x: float = 0.0, y: float = 0.0,
                 yaw: float = 0.0, v: float = 0.0, w: float = 0.0) -> None:
        require_finite(x=x, y=y, yaw=yaw, v=v, w=w)
        self.params = params
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.body = pymunk.Body(params.robot.mass, params.robot.inertia)
        self.body.position = (x, y)
        self.body.angle = yaw
        self.body.velocity = (v * math.cos(yaw), v * math.sin(yaw))
        self.body.angular_velocity = w
        self.space.add(self.body)  # no shapes: nothing to collide with on an empty floor
        self._tau_left = 0.0
        self._tau_right = 0.0
        self.last_lateral_impulse = 0.0  # [N s] applied in the last step

    # ---- commands -----------------------------------------------------------------
    def set_torques(self, tau_left: float, tau_right: float) -> tuple[float, float]:
        """
        Hold these wheel torques [N m] until the next call; returns them saturated.

        Non-finite torques raise ValueError (the node filters them).
        """
        require_finite(tau_left=tau_left, tau_right=tau_right)
        lim = self.params.torque_limit
        self._tau_left = min(max(float(tau_left), -lim), lim)
        self._tau_right = min(max(float(tau_right), -lim), lim)
        return self._tau_left, self._tau_right

    def set_params(self, params: PhysicsParams) -> None:
        """Change the limits mid-run (the robot and physics_dt are fixed per body)."""
        if (params.robot, params.physics_dt) != (self.params.robot, self.params.physics_dt):
            raise ValueError("the robot (mass, inertia, half_track, wheel_radius) and physics_dt "
                             "are fixed per run")
        self.params = params
        self.set_torques(self._tau_left, self._tau_right)

    # ---- integration ----------------------------------------------------------------
    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` pymunk steps of ``physics_dt`` with the held torques."""
        p = self.params
        body = self.body
        space = self.space
        dt = p.physics_dt
        f_left, f_right = wheel_forces(self._tau_left, self._tau_right, p.robot)
        left_point = (0.0, p.robot.half_track)
        right_point = (0.0, -p.robot.half_track)
        m = p.robot.mass
        max_impulse = p.lateral_force_limit * dt if p.lateral_force_limit > 0.0 else math.inf
        origin = (0.0, 0.0)
        # Chipmunk's functions themselves (what Body and Space call, minus their per-call
        # Python checks): the physics steps are most of a run's Python work.
        lib, cp_body, cp_space = _chipmunk(body, space)
        apply_force = lib.cpBodyApplyForceAtLocalPoint
        apply_impulse = lib.cpBodyApplyImpulseAtLocalPoint
        space_step = lib.cpSpaceStep
        get_velocity = lib.cpBodyGetVelocity
        get_angle = lib.cpBodyGetAngle
        get_angular_velocity = lib.cpBodyGetAngularVelocity
        cos, sin = math.cos, math.sin
        left_force, right_force = (f_left, 0.0), (f_right, 0.0)
        impulse = self.last_lateral_impulse
        for _ in range(n_steps):
            apply_force(cp_body, left_force, left_point)
            apply_force(cp_body, right_force, right_point)
            space_step(cp_space, dt)
            # No-slip: cancel the centre's lateral velocity with an impulse at the centre
            # (no moment about it), capped by the side friction. The impulse acts along the
            # wheel axle at mid-step orientation (half a step back), so that, like the
            # continuous constraint force, it turns the velocity without changing the speed.
            velocity = get_velocity(cp_body)
            lateral = _body_velocity(get_angle(cp_body), velocity.x, velocity.y)[1]
            half_turn = 0.5 * get_angular_velocity(cp_body) * dt
            c_half = cos(half_turn)
            impulse = -m * lateral / c_half
            if impulse > max_impulse:
                impulse = max_impulse
            elif impulse < -max_impulse:
                impulse = -max_impulse
            apply_impulse(cp_body, (impulse * sin(half_turn), impulse * c_half), origin)
        self.last_lateral_impulse = impulse

    def advance(self, duration: float) -> int:
        """Advance by ``duration`` [s], rounded to whole physics steps; returns the count."""
        n = int(round(duration / self.params.physics_dt))
        if n < 0:
            raise ValueError(f"duration must be >= 0, got {duration}")
        self.step(n)
        return n

    # ---- read-out -------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """[x, y, yaw, v, w]: yaw is continuous (not wrapped)."""
        b = self.body
        yaw = b.angle
        v = _body_velocity(yaw, *b.velocity)[0]
        x, y = b.position
        return np.array([x, y, yaw, v, b.angular_velocity])

    @property
    def lateral_velocity(self) -> float:
        """Sideways velocity of the centre [m/s] (0 unless slipping)."""
        return _body_velocity(self.body.angle, *self.body.velocity)[1]

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Wheel angular speeds (omega_L, omega_R) [rad/s], rolling with the body."""
        _, _, _, v, w = self.state
        return wheel_speeds_from_twist(v, w, self.params.robot)
