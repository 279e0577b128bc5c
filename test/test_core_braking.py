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


"""The controlled stop's laws: the braking velocity loop and the search turn (laws.py)."""
from __future__ import annotations

import math

import pytest

from visionpf_ros.core.control.laws import (Estimates, Reference, braking_law,
                                            search_turn_rate)
from visionpf_ros.core.control.robot import RobotParams, accelerations_from_commands

ROBOT = RobotParams(mass=10.0, inertia=1.0, half_track=0.5, wheel_radius=0.25)
EST = Estimates.from_model(RobotParams(mass=5.0, inertia=0.5), gamma=1.0)
MODEL = RobotParams.from_p(EST.q1, EST.q4, ROBOT.half_track, ROBOT.wheel_radius)


def test_on_the_ramp_the_stop_commands_only_the_ramp_s_deceleration() -> None:
    u_com, u_dif = braking_law(0.4, 0.0, Reference(0.4, -1.0), 0.0, EST, ROBOT, 4.0)
    v_dot, w_dot = accelerations_from_commands(u_com, u_dif, MODEL)
    assert v_dot == pytest.approx(-1.0) and w_dot == 0.0


def test_off_the_ramp_the_loop_pulls_back_with_the_stop_gain() -> None:
    u_com, u_dif = braking_law(0.5, 0.2, Reference(0.4, -1.0), 0.0, EST, ROBOT, 4.0)
    v_dot, w_dot = accelerations_from_commands(u_com, u_dif, MODEL)
    assert v_dot == pytest.approx(-1.0 - 4.0 * 0.1) and w_dot == pytest.approx(-4.0 * 0.2)


def test_the_model_is_the_estimates_with_the_known_geometry() -> None:
    """q4 = p2 scales the speed command, q1 = p1 the turn command; the robot's m, I do not."""
    ref = Reference(0.0, -1.0)
    u_com, u_dif = braking_law(0.0, -0.5, ref, 0.0, EST, ROBOT, 2.0)
    heavy = RobotParams(mass=50.0, inertia=7.0, half_track=0.5, wheel_radius=0.25)
    assert braking_law(0.0, -0.5, ref, 0.0, EST, heavy, 2.0) == (u_com, u_dif)
    doubled = Estimates(EST.gamma, 2 * EST.q1, EST.q2, EST.q3, 2 * EST.q4)
    u_com2, u_dif2 = braking_law(0.0, -0.5, ref, 0.0, doubled, ROBOT, 2.0)
    assert u_com2 == pytest.approx(2 * u_com) and u_dif2 == pytest.approx(2 * u_dif)


def test_the_search_turn_rate_is_tracked() -> None:
    _, u_dif = braking_law(0.0, 0.0, Reference(0.0), 1.0, EST, ROBOT, 4.0)
    assert u_dif > 0.0  # turning left (w > 0) needs tau_right > tau_left


@pytest.mark.parametrize("last_rho, sign", [(0.3, 1.0), (-0.3, -1.0), (0.0, 1.0)])
def test_the_search_turns_towards_the_line_s_side_for_the_duration(last_rho, sign) -> None:
    duration = 2.0 * math.pi
    assert search_turn_rate(0.0, last_rho, 1.0, duration) == sign * 1.0
    assert search_turn_rate(duration - 1e-9, last_rho, 1.0, duration) == sign * 1.0
    assert search_turn_rate(duration, last_rho, 1.0, duration) == 0.0


def test_no_search_without_a_rate_or_a_last_frame() -> None:
    assert search_turn_rate(0.0, 0.3, 0.0, 0.0) == 0.0
    assert search_turn_rate(0.0, None, 1.0, 2.0 * math.pi) == 0.0
