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
Lyapunov checks along the continuous closed loop.

The reference plant and the law integrated together with RK4 (the law evaluated at every
stage), for random initial states and parameter errors; and convergence from the paper's
set-up with every estimate 50 % off.
"""
import math

import numpy as np
import pytest
from _lyapunov_helpers import DT, TOLERANCE, rk4

from visionpf_ros.core.geometry.camera import CameraMount, GroundLine, line_features
from visionpf_ros.core.control.laws import (Estimates, Gains, Measurement, Reference,
                                            adaptive_dynamic_law, adaptive_kinematic_law,
                                            dynamic_law, kinematic_law, lyapunov_tracking,
                                            lyapunov_v1, lyapunov_v2, lyapunov_v4)
from visionpf_ros.core.control.plant import ReferencePlant
from visionpf_ros.core.control.robot import (RobotParams, commands_from_force_moment,
                                             torques_from_commands)

LINE = GroundLine.from_slope_intercept(1.0, 0.0)
TRUE_ROBOT = RobotParams()
GAINS = Gains()


def features(x, gamma_true):
    return line_features(x[0], x[1], x[2], LINE, CameraMount(height=1.0 / gamma_true))


# --- kinematic loops: state [x, y, yaw, (gamma_hat)], v given ---------------------------

def kinematic_closed_loop(x, v, gamma_true, ref, adaptive):
    rho, theta = features(x, gamma_true)
    meas = Measurement(rho, theta, v, 0.0)
    if adaptive:
        out = adaptive_kinematic_law(meas, ref, x[3], GAINS)
    else:
        out = kinematic_law(meas, ref, gamma_true, GAINS)
    dx = [v * math.cos(x[2]), v * math.sin(x[2]), out.w]
    return np.array(dx + ([out.gamma_dot] if adaptive else [])), out


def random_pose(rng):
    # start with the line in view and heading within 80 degrees of it
    x0 = rng.uniform(-1.0, 1.0)
    y0 = x0 + rng.uniform(-1.4, 1.4) * math.sqrt(2.0)
    return [x0, y0, math.pi / 4 + rng.uniform(-1.4, 1.4)]


@pytest.mark.parametrize("seed", range(6))
def test_v1_never_increases_under_theorem_1(seed):
    rng = np.random.default_rng(seed)
    x = np.array(random_pose(rng))
    v, gamma = rng.uniform(0.2, 2.0), rng.uniform(0.5, 2.0)
    ref = Reference(v)
    values = []
    for _ in range(int(10.0 / DT)):
        _, out = kinematic_closed_loop(x, v, gamma, ref, adaptive=False)
        values.append(lyapunov_v1(out.error.e))
        x = rk4(lambda s: kinematic_closed_loop(s, v, gamma, ref, False)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE
    assert values[-1] < 1e-6 * max(values[0], 1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_v2_never_increases_under_eq_11(seed):
    rng = np.random.default_rng(100 + seed)
    v, gamma = rng.uniform(0.2, 2.0), rng.uniform(0.5, 2.0)
    x = np.array(random_pose(rng) + [gamma * rng.uniform(0.5, 1.5)])
    ref = Reference(v)
    values = []
    for _ in range(int(10.0 / DT)):
        _, out = kinematic_closed_loop(x, v, gamma, ref, adaptive=True)
        values.append(lyapunov_v2(out.error.e, x[3], gamma, GAINS.lambda_gamma))
        x = rk4(lambda s: kinematic_closed_loop(s, v, gamma, ref, True)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE
    assert abs(features(x, gamma)[0]) < 0.05


# --- dynamic loops: state [x, y, yaw, v, w, (gamma, q1..q4)] -----------------------------

def dynamic_closed_loop(x, ref, gamma_true, nominal=None):
    """Theorem 2 with exact parameters (nominal None) or the adaptive law (x[5:])."""
    rho, theta = features(x, gamma_true)
    meas = Measurement(rho, theta, x[3], x[4])
    plant = ReferencePlant(TRUE_ROBOT)
    if nominal is None:
        out = dynamic_law(meas, ref, TRUE_ROBOT, gamma_true, GAINS)
        u_com, u_dif = commands_from_force_moment(out.force, out.moment, TRUE_ROBOT)
        rates = []
    else:
        out = adaptive_dynamic_law(meas, ref, Estimates(*x[5:]), GAINS)
        u_com, u_dif, rates = out.u_com, out.u_dif, list(out.rates)
    tau = torques_from_commands(u_com, u_dif)
    return np.concatenate([plant.derivatives(x[:5], *tau), rates]), out


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4))
def test_theorem_2_function_never_increases(seed):
    rng = np.random.default_rng(200 + seed)
    ref = Reference(rng.uniform(0.3, 2.0))
    x = np.array(random_pose(rng) + [rng.uniform(0, 1), rng.uniform(-0.5, 0.5)])
    values = []
    for _ in range(int(10.0 / DT)):
        _, out = dynamic_closed_loop(x, ref, 1.0)
        values.append(lyapunov_tracking(out.error.e, out.z2, out.z3))
        x = rk4(lambda s: dynamic_closed_loop(s, ref, 1.0)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE
    assert values[-1] < 1e-3 * values[0]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4))
def test_v4_never_increases_under_eq_14(seed):
    rng = np.random.default_rng(300 + seed)
    ref = Reference(rng.uniform(0.3, 2.0))
    true = Estimates.from_model(TRUE_ROBOT, 1.0)
    start = [q * rng.uniform(0.5, 1.5) for q in true.as_tuple()]
    x = np.array(random_pose(rng) + [rng.uniform(0, 1), rng.uniform(-0.5, 0.5)] + start)
    values = []
    for _ in range(int(10.0 / DT)):
        _, out = dynamic_closed_loop(x, ref, 1.0, nominal=True)
        values.append(lyapunov_v4(out.error.e, out.z2, out.z3, Estimates(*x[5:]), true,
                                  TRUE_ROBOT, GAINS))
        x = rk4(lambda s: dynamic_closed_loop(s, ref, 1.0, nominal=True)[0], x, DT)
    assert np.max(np.diff(values)) <= TOLERANCE * max(1.0, values[0])
    assert abs(features(x, 1.0)[0]) < 0.05


def test_theorem_2_is_eq_14_with_frozen_exact_estimates():
    """
    Theorem 2's Gamma equals eq. 14's u_dif with exact, frozen estimates.

    When the estimates are the true values and the gamma update is switched off: the two
    laws share one derivation.
    """
    rng = np.random.default_rng(7)
    for _ in range(200):
        meas = Measurement(*rng.uniform([-1.5, -1.5, -2, -2], [1.5, 1.5, 2, 2]))
        ref = Reference(rng.uniform(-2, 2), rng.uniform(-1, 1))
        gamma = rng.uniform(0.5, 2)
        robot = RobotParams(*rng.uniform([1, 0.1, 0.1, 0.05], [20, 3, 1, 0.5]))
        dyn = dynamic_law(meas, ref, robot, gamma, GAINS)
        # lambda_gamma -> 0 is not a valid gain; compare with a tiny one instead
        frozen = Gains(lambda_gamma=1e-12)
        ada = adaptive_dynamic_law(meas, ref, Estimates.from_model(robot, gamma), frozen)
        u_com, u_dif = commands_from_force_moment(dyn.force, dyn.moment, robot)
        assert ada.u_dif == pytest.approx(u_dif, rel=1e-9, abs=1e-9)
        assert ada.u_com == pytest.approx(u_com, rel=1e-12, abs=1e-12)
        assert ada.w_r == pytest.approx(dyn.w_r)


# --- the paper's set-up, every estimate 50 % off ----------------------------------------

def converge_from_paper_setup(law):
    """Continuous loop (1 ms, law at every RK4 stage); returns final |rho|, |theta|."""
    half = RobotParams(5.0, 0.5, 0.5, 0.25)
    ref = Reference(0.5)
    x = np.array([0.0, -2.0, 0.0, 0.0, 0.0] + list(Estimates.from_model(half, 0.5).as_tuple()))

    def f(s):
        rho, theta = features(s, 1.0)
        meas = Measurement(rho, theta, s[3], s[4])
        est = Estimates(*s[5:])
        rates = np.zeros(5)
        if law == "kinematic":
            w = kinematic_law(meas, ref, est.gamma, GAINS).w
            dx = [s[3] * math.cos(s[2]), s[3] * math.sin(s[2]), w, GAINS.k_v * (ref.v_d - s[3]), 0]
            return np.concatenate([dx, rates])
        if law == "kinematic_adaptive":
            out = adaptive_kinematic_law(meas, ref, est.gamma, GAINS)
            rates[0] = out.gamma_dot
            dx = [s[3] * math.cos(s[2]), s[3] * math.sin(s[2]), out.w,
                  GAINS.k_v * (ref.v_d - s[3]), 0]
            return np.concatenate([dx, rates])
        if law == "dynamic":
            robot = RobotParams.from_p(est.q1, est.q4, 0.5, 0.25)
            out = dynamic_law(meas, ref, robot, est.gamma, GAINS)
            u = commands_from_force_moment(out.force, out.moment, robot)
        else:
            out = adaptive_dynamic_law(meas, ref, est, GAINS)
            u, rates = (out.u_com, out.u_dif), np.array(out.rates)
        tau = torques_from_commands(*u)
        return np.concatenate([ReferencePlant(TRUE_ROBOT).derivatives(s[:5], *tau), rates])

    for _ in range(int(30.0 / 1e-3)):
        x = rk4(f, x, 1e-3)
    rho, theta = features(x, 1.0)
    return abs(rho), abs(theta)


@pytest.mark.slow
@pytest.mark.parametrize("law", ["kinematic", "kinematic_adaptive", "dynamic", "adaptive"])
def test_each_law_converges_from_the_paper_setup_with_estimates_50_percent_off(law):
    rho, theta = converge_from_paper_setup(law)
    assert rho < 0.01 and theta < 0.01
