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

"""pymunk robot vs the analytic model (visionpf_ros.core.control.plant.ReferencePlant, RK4)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim_node.physics import DiffDrivePhysics, PhysicsParams
from visionpf_ros.core.control.plant import ReferencePlant
from visionpf_ros.core.control.robot import RobotParams, force_moment_from_torques

PAPER = PhysicsParams()  # m = 10 kg, I = 1 kg m^2, l = 0.5 m, r = 0.25 m
ROBOT = PAPER.robot


def torque_profile(kind: str, t: float) -> tuple[float, float]:
    if kind == "turn":  # accelerate while turning both ways
        return 1.0 + 0.5 * math.sin(3.0 * t), 1.2 + 0.5 * math.cos(2.0 * t)
    if kind == "spin":  # opposite torques: turn on the spot
        return -0.3, 0.3
    if kind == "brake":  # forward then reverse thrust
        return (1.5, 1.5) if t < 1.5 else (-1.0, -0.8)
    raise ValueError(kind)


def run_both(kind: str, duration: float, physics_dt: float, start=(0.0, -2.0, 0.0, 0.0, 0.0),
             command_period: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Feed the same zero-order-hold torque commands to the pymunk robot and the RK4 plant."""
    sim = DiffDrivePhysics(PhysicsParams(physics_dt=physics_dt), *start)
    plant = ReferencePlant(ROBOT)
    state = np.array(start, dtype=float)
    n_cmd = int(round(duration / command_period))
    rk_steps = 20
    for k in range(n_cmd):
        tau_l, tau_r = torque_profile(kind, k * command_period)
        sim.set_torques(tau_l, tau_r)
        sim.advance(command_period)
        for _ in range(rk_steps):
            state = plant.step(state, tau_l, tau_r, command_period / rk_steps)
    return sim.state, state


@pytest.mark.parametrize("kind", ["turn", "spin", "brake"])
def test_pymunk_matches_the_analytic_unicycle(kind: str) -> None:
    sim, ref = run_both(kind, 3.0, 0.001)
    err = sim - ref
    # Stated tolerance at physics_dt = 1 ms over 3 s: position 5 mm, yaw half a step of
    # rotation (+ 0.1 mrad), speeds 1e-4. The no-slip impulse conserves speed; the pose
    # error is the O(dt) lag of pymunk's semi-implicit Euler (yaw lags by w dt / 2).
    assert math.hypot(err[0], err[1]) < 5e-3, err
    assert abs(err[2]) < 0.5 * abs(ref[4]) * 0.001 + 1e-4, err
    assert abs(err[3]) < 1e-4, err
    assert abs(err[4]) < 1e-6, err


def test_error_shrinks_linearly_with_the_physics_step() -> None:
    coarse = np.subtract(*run_both("turn", 2.0, 0.002))
    fine = np.subtract(*run_both("turn", 2.0, 0.0005))
    ratio = math.hypot(*coarse[:2]) / math.hypot(*fine[:2])
    assert 3.0 < ratio < 5.5, ratio  # first order: 4x smaller for a 4x smaller step


def test_forward_force_and_yaw_moment_signs() -> None:
    sim = DiffDrivePhysics(PAPER)
    sim.set_torques(0.0, 1.0)  # right wheel pushes: counter-clockwise turn, forward
    sim.advance(0.1)
    x, y, yaw, v, w = sim.state
    assert v == pytest.approx(1.0 / ROBOT.wheel_radius / ROBOT.mass * 0.1, rel=1e-6)
    assert w == pytest.approx(ROBOT.half_track / ROBOT.wheel_radius / ROBOT.inertia * 0.1,
                              rel=1e-6)
    assert yaw > 0.0 and x > 0.0 and y > 0.0


@pytest.mark.parametrize("tau", [(1.0, 2.0), (-0.7, 0.4), (3.0, -3.0)])
def test_wheel_forces_at_their_points_give_the_resultant_of_eq_5(tau) -> None:
    """Pymunk sums the two wheel forces at y = +-l into force_moment_from_torques (eq. 5)."""
    robot = RobotParams(mass=4.0, inertia=0.3, half_track=0.2, wheel_radius=0.1)
    sim = DiffDrivePhysics(PhysicsParams(robot=robot), yaw=0.7)
    sim.set_torques(*tau)
    sim.step(1)  # from rest: the lateral impulse is zero after one step
    force, moment = force_moment_from_torques(*tau, robot)
    dt = PAPER.physics_dt
    assert sim.state[3] == pytest.approx(force / robot.mass * dt, rel=1e-9)
    assert sim.state[4] == pytest.approx(moment / robot.inertia * dt, rel=1e-9)


def test_torque_limit_saturates_what_is_applied() -> None:
    sim = DiffDrivePhysics(PhysicsParams(torque_limit=2.0))
    assert sim.set_torques(5.0, -7.0) == (2.0, -2.0)
    sim.advance(0.5)
    assert sim.state[4] == pytest.approx(-2 * 2.0 * ROBOT.half_track / ROBOT.wheel_radius * 0.5,
                                         rel=1e-6)
    with pytest.raises(ValueError, match="tau_left"):
        sim.set_torques(float("nan"), 0.0)


def test_no_slip_holds_and_finite_side_friction_lets_it_slide() -> None:
    # Fast turn: centripetal demand m v w ~ 10 * 2 * 2 = 40 N.
    ideal = DiffDrivePhysics(PAPER, v=2.0, w=2.0)
    slippery = DiffDrivePhysics(PhysicsParams(lateral_force_limit=5.0), v=2.0, w=2.0)
    for sim in (ideal, slippery):
        sim.advance(0.5)
    assert abs(ideal.lateral_velocity) < 1e-9
    assert abs(slippery.lateral_velocity) > 0.1
    assert abs(slippery.last_lateral_impulse) == pytest.approx(5.0 * PAPER.physics_dt)
    # No-slip: on the circle of radius v / w = 1 m about (0, 1), at constant speed.
    x, y = ideal.state[:2]
    assert math.hypot(x, y - 1.0) == pytest.approx(1.0, abs=2e-3)
    assert ideal.state[3] == pytest.approx(2.0, abs=1e-9)
    # Sliding: it drifts out of that circle, and the body's forward speed drops as the
    # velocity lags behind the heading.
    x, y = slippery.state[:2]
    assert math.hypot(x, y - 1.0) > 1.2
    assert slippery.state[3] < 1.5


def test_wheel_speeds_roll_with_the_body() -> None:
    sim = DiffDrivePhysics(PAPER, v=1.0, w=0.4)
    omega_l, omega_r = sim.wheel_speeds
    assert omega_l == pytest.approx((1.0 - 0.5 * 0.4) / 0.25)
    assert omega_r == pytest.approx((1.0 + 0.5 * 0.4) / 0.25)


@pytest.mark.parametrize("bad, field", [({"torque_limit": 0.0}, "torque_limit"),
                                        ({"physics_dt": float("nan")}, "physics_dt"),
                                        ({"lateral_force_limit": -1.0}, "lateral_force_limit")])
def test_bad_parameters_are_rejected(bad, field) -> None:
    with pytest.raises(ValueError, match=field):
        PhysicsParams(**bad)


def test_the_robot_is_fixed_per_run_and_the_limits_are_not() -> None:
    sim = DiffDrivePhysics(PAPER)
    sim.set_torques(5.0, -7.0)
    sim.set_params(PhysicsParams(torque_limit=2.0, lateral_force_limit=3.0))
    assert sim.set_torques(5.0, -7.0) == (2.0, -2.0)
    with pytest.raises(ValueError, match="fixed per run"):
        sim.set_params(PhysicsParams(robot=RobotParams(mass=5.0)))
    with pytest.raises(ValueError, match="fixed per run"):
        sim.set_params(PhysicsParams(physics_dt=0.002))
