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
Lyapunov checks along the continuous closed loop on a circle (curvature feed-forward).

As test/test_core_lyapunov.py does for the line: the reference plant and each law integrated
together with RK4 (the law at every stage, fed the true features of a circular path with
their image-plane curvature); V1, V2, Theorem 2's V and V4 never increase, and the robot
converges onto the circle. Without the feed-forward the same loop keeps a steady offset.
"""
import math

import numpy as np
import pytest
from _lyapunov_helpers import DT, TOLERANCE, rk4

from visionpf_ros.core.geometry.camera import CameraMount
from visionpf_ros.core.control.laws import (Estimates, Gains, Measurement, Reference,
                                            adaptive_dynamic_law, adaptive_kinematic_law,
                                            dynamic_law, kinematic_law, lyapunov_tracking,
                                            lyapunov_v1, lyapunov_v2, lyapunov_v4)
from visionpf_ros.core.geometry.path import Path
from visionpf_ros.core.control.plant import ReferencePlant
from visionpf_ros.core.control.robot import (RobotParams, commands_from_force_moment,
                                             torques_from_commands)

pytestmark = pytest.mark.slow  # RK4 integrations of the closed loop on circles

TRUE_ROBOT = RobotParams()
GAINS = Gains()


def circle_case(rng):
    """Draw a circle (radius 1-3 m, either direction) and a start pose off it."""
    radius = rng.uniform(1.0, 3.0)
    swept = 2 * math.pi * rng.choice([-1.0, 1.0])
    path = Path.arc(0.0, 0.0, radius, 0.0, swept)
    angle = rng.uniform(-math.pi, math.pi)
    r = radius + rng.uniform(-0.4, 0.6)
    tangent = angle + math.copysign(math.pi / 2, swept)
    return path, [r * math.cos(angle), r * math.sin(angle), tangent + rng.uniform(-0.8, 0.8)]


def measurement(path, x, gamma_true, v, w, feedforward=True):
    rho, theta, kappa, _ = path.features(x[0], x[1], x[2], CameraMount(height=1.0 / gamma_true))
    return Measurement(rho, theta, v, w, kappa if feedforward else 0.0)


# eq. 11 without the controller's projection: with lambda_gamma = 10 the estimate can cross 0
# on a tight circle (V2 bounds |gamma_hat - gamma|, not its sign); a smaller gain keeps it > 0
SLOW_GAMMA = Gains(lambda_gamma=2.0)


def kinematic_closed_loop(path, x, v, gamma_true, ref, adaptive, feedforward=True):
    meas = measurement(path, x, gamma_true, v, 0.0, feedforward)
    if adaptive:
        out = adaptive_kinematic_law(meas, ref, x[3], SLOW_GAMMA)
    else:
        out = kinematic_law(meas, ref, gamma_true, GAINS)
    dx = [v * math.cos(x[2]), v * math.sin(x[2]), out.w]
    return np.array(dx + ([out.gamma_dot] if adaptive else [])), out


@pytest.mark.parametrize("seed", range(4))
def test_v1_never_increases_under_theorem_1_on_a_circle(seed):
    rng = np.random.default_rng(1000 + seed)
    path, pose = circle_case(rng)
    x = np.array(pose)
    v, gamma = rng.uniform(0.2, 1.5), rng.uniform(0.5, 2.0)
    ref = Reference(v)
    values = []
    for _ in range(int(10.0 / DT)):
        _, out = kinematic_closed_loop(path, x, v, gamma, ref, adaptive=False)
        values.append(lyapunov_v1(out.error.e))
        x = rk4(lambda s: kinematic_closed_loop(path, s, v, gamma, ref, False)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE
    assert values[-1] < 1e-6 * max(values[0], 1e-3)


@pytest.mark.parametrize("seed", range(4))
def test_v2_never_increases_under_eq_11_on_a_circle(seed):
    rng = np.random.default_rng(1100 + seed)
    path, pose = circle_case(rng)
    v, gamma = rng.uniform(0.2, 1.5), rng.uniform(0.5, 2.0)
    x = np.array(pose + [gamma * rng.uniform(0.5, 1.5)])
    ref = Reference(v)
    values = []
    for _ in range(int(15.0 / DT)):
        _, out = kinematic_closed_loop(path, x, v, gamma, ref, adaptive=True)
        values.append(lyapunov_v2(out.error.e, x[3], gamma, SLOW_GAMMA.lambda_gamma))
        x = rk4(lambda s: kinematic_closed_loop(path, s, v, gamma, ref, True)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE
    assert abs(path.nearest(x[0], x[1]).distance) < 0.05


FLOOR = 0.02  # projection floor of q1..q4 (the true values are far above it)


def projected(estimates, rates):
    """
    Continuous-time projection of q1..q4 onto q_i >= FLOOR, as the controller's clipping.

    A rate that would push an estimate below the floor is zeroed; with the true value
    inside the box this only removes terms of V4_dot that are <= 0. (gamma_hat is not
    projected: its rate enters f1, so SLOW_GAMMA's smaller gain keeps it positive.)
    """
    return [rates[0]] + [0.0 if (x <= FLOOR and r < 0.0) else r
                         for x, r in zip(estimates[1:], rates[1:])]


def dynamic_closed_loop(path, x, ref, gamma_true, adaptive, feedforward=True):
    meas = measurement(path, x, gamma_true, x[3], x[4], feedforward)
    plant = ReferencePlant(TRUE_ROBOT)
    if not adaptive:
        out = dynamic_law(meas, ref, TRUE_ROBOT, gamma_true, GAINS)
        u_com, u_dif = commands_from_force_moment(out.force, out.moment, TRUE_ROBOT)
        rates = []
    else:
        out = adaptive_dynamic_law(meas, ref, Estimates(*x[5:]), SLOW_GAMMA)
        u_com, u_dif, rates = out.u_com, out.u_dif, projected(x[5:], out.rates)
    tau = torques_from_commands(u_com, u_dif)
    return np.concatenate([plant.derivatives(x[:5], *tau), rates]), out


@pytest.mark.parametrize("seed", range(3))
def test_theorem_2_function_never_increases_on_a_circle(seed):
    rng = np.random.default_rng(1200 + seed)
    path, pose = circle_case(rng)
    ref = Reference(rng.uniform(0.3, 1.5))
    x = np.array(pose + [rng.uniform(0, 1), rng.uniform(-0.5, 0.5)])
    values = []
    for _ in range(int(10.0 / DT)):
        _, out = dynamic_closed_loop(path, x, ref, 1.0, adaptive=False)
        values.append(lyapunov_tracking(out.error.e, out.z2, out.z3))
        x = rk4(lambda s: dynamic_closed_loop(path, s, ref, 1.0, False)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE
    assert values[-1] < 1e-3 * values[0]


@pytest.mark.parametrize("seed", range(3))
def test_v4_never_increases_under_eq_14_on_a_circle(seed):
    rng = np.random.default_rng(1300 + seed)
    path, pose = circle_case(rng)
    ref = Reference(rng.uniform(0.3, 1.5))
    true = Estimates.from_model(TRUE_ROBOT, 1.0)
    start = [q * rng.uniform(0.5, 1.5) for q in true.as_tuple()]
    x = np.array(pose + [rng.uniform(0, 1), rng.uniform(-0.5, 0.5)] + start)
    values = []
    for _ in range(int(15.0 / DT)):
        _, out = dynamic_closed_loop(path, x, ref, 1.0, adaptive=True)
        values.append(lyapunov_v4(out.error.e, out.z2, out.z3, Estimates(*x[5:]), true,
                                  TRUE_ROBOT, SLOW_GAMMA))
        x = rk4(lambda s: dynamic_closed_loop(path, s, ref, 1.0, True)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE * max(1.0, values[0])
    assert abs(path.nearest(x[0], x[1]).distance) < 0.05


def test_without_feed_forward_the_circle_leaves_a_steady_offset():
    """The straight-line law (kappa fed as 0) settles off a 1 m circle; the curved one on it."""
    path = Path.arc(0.0, 0.0, 1.0)
    ref = Reference(0.5)
    offsets = {}
    for feedforward in (True, False):
        x = np.array([1.3, 0.0, math.pi / 2, 0.0, 0.0])
        for _ in range(int(30.0 / 5e-3)):
            x = rk4(lambda s: dynamic_closed_loop(path, s, ref, 1.0, False, feedforward)[0],
                    x, 5e-3)
        offsets[feedforward] = abs(path.nearest(x[0], x[1]).distance)
    assert offsets[True] < 1e-4
    assert offsets[False] > 0.05


def varying_reference(t, exact_derivative=True):
    """Return a bounded v_d(t) = 0.8 + 0.5 sin(0.9 t) with its derivative (or 0, a wrong one)."""
    return Reference(0.8 + 0.5 * math.sin(0.9 * t),
                     0.45 * math.cos(0.9 * t) if exact_derivative else 0.0)


def varying_closed_loop(path, x, adaptive, exact_derivative=True):
    """Return the closed loop with the time t as the last state, v_d = varying_reference(t)."""
    ref = varying_reference(x[-1], exact_derivative)
    dx, out = dynamic_closed_loop(path, x[:-1], ref, 1.0, adaptive)
    return np.concatenate([dx, [1.0]]), out


@pytest.mark.parametrize("adaptive", [False, True])
def test_lyapunov_functions_never_increase_with_a_time_varying_v_d(adaptive):
    """docs/controller.md, "Regulated speed": Theorem 2's V and V4 with v_d(t), v_d_dot(t)."""
    rng = np.random.default_rng(1400 + adaptive)
    path, pose = circle_case(rng)
    true = Estimates.from_model(TRUE_ROBOT, 1.0)
    start = [q * rng.uniform(0.5, 1.5) for q in true.as_tuple()] if adaptive else []
    x = np.array(pose + [rng.uniform(0, 1), rng.uniform(-0.5, 0.5)] + start + [0.0])
    values, z3 = [], []
    for _ in range(int(15.0 / DT)):
        _, out = varying_closed_loop(path, x, adaptive)
        if adaptive:
            values.append(lyapunov_v4(out.error.e, out.z2, out.z3, Estimates(*x[5:-1]), true,
                                      TRUE_ROBOT, SLOW_GAMMA))
        else:
            values.append(lyapunov_tracking(out.error.e, out.z2, out.z3))
        z3.append(out.z3)
        x = rk4(lambda s: varying_closed_loop(path, s, adaptive)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE * max(1.0, values[0])
    assert abs(path.nearest(x[0], x[1]).distance) < 0.05
    assert abs(z3[-1]) < 0.05  # v follows the varying v_d


def test_a_v_d_dot_that_is_not_v_d_s_derivative_breaks_the_argument():
    """The negative control: fed v_d_dot = 0 with a varying v_d, Theorem 2's V rises."""
    rng = np.random.default_rng(1400)
    path, pose = circle_case(rng)
    x = np.array(pose + [0.8, 0.0, 0.0])
    values = []
    for _ in range(int(15.0 / DT)):
        _, out = varying_closed_loop(path, x, False, exact_derivative=False)
        values.append(lyapunov_tracking(out.error.e, out.z2, out.z3))
        x = rk4(lambda s: varying_closed_loop(path, s, False, exact_derivative=False)[0], x,
                DT)
    assert np.max(np.diff(values)) > 1e-6
