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
Issue 30, point 1: the regulated speed profile (curvature, tape end, confidence, jerk limit).

The free functions of speed_regulation.py, the profile's rise and fall, and the supervisor
closed around the reference plant on a straight tape that ends: the robot stops at the end.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from visionpf_ros.core.control.laws import Reference
from visionpf_ros.core.control.plant import ReferencePlant
from visionpf_ros.core.control.robot import RobotParams
from visionpf_ros.core.control.speed_regulation import (RegulatedSpeed, RegulationSettings,
                                                        allowed_speed, braking_speed_limit,
                                                        confidence_speed_limit,
                                                        curvature_speed_limit)
from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor

ALL_ON = RegulationSettings(regulate_curvature=True, regulate_tape_end=True,
                            regulate_confidence=True)


def test_curvature_limit_is_the_lateral_acceleration_limit() -> None:
    assert curvature_speed_limit(2.5, 0.4) == pytest.approx(0.4)  # 0.4 m bend
    assert curvature_speed_limit(-2.5, 0.4) == pytest.approx(0.4)  # either direction
    assert curvature_speed_limit(0.0, 0.4) == math.inf
    assert curvature_speed_limit(math.nan, 0.4) == math.inf
    s = RegulationSettings(regulate_curvature=True, max_lateral_accel=0.4)
    assert allowed_speed(1.0, s, kappa=2.5) == pytest.approx(0.4)
    assert allowed_speed(1.0, s, kappa=0.1) == 1.0  # the profile's v_d bounds it
    assert allowed_speed(1.0, s, kappa=1e3) == s.min_regulated_speed  # the floor
    assert allowed_speed(1.0, RegulationSettings(), kappa=2.5) == 1.0  # flag off


def test_a_bend_in_view_is_reached_at_its_speed() -> None:
    s = RegulationSettings(regulate_curvature=True, max_lateral_accel=0.4, regulation_decel=0.5)
    # bend of 0.4 m radius 0.5 m ahead: v^2 = 0.16 + 2 * 0.5 * 0.5
    assert allowed_speed(2.0, s, preview=(2.5, 0.5)) == pytest.approx(math.sqrt(0.66))
    assert allowed_speed(2.0, s, preview=(2.5, 0.0)) == pytest.approx(0.4)


def test_the_tape_end_is_a_stop_at_it() -> None:
    s = RegulationSettings(regulate_tape_end=True, regulation_decel=0.5)
    assert braking_speed_limit(0.25, 0.5) == pytest.approx(0.5)
    assert allowed_speed(1.0, s, end_distance=0.25) == pytest.approx(0.5)
    assert allowed_speed(1.0, s, end_distance=0.0) == 0.0
    assert allowed_speed(1.0, s, end_distance=-0.1) == 0.0  # passed: stay stopped
    # no end in view: one can appear no nearer than the visible length
    assert allowed_speed(2.0, s, visible_length=1.0) == pytest.approx(1.0)
    assert allowed_speed(2.0, s) == 2.0
    margin = RegulationSettings(regulate_tape_end=True, regulation_decel=0.5, end_margin=0.1)
    assert allowed_speed(1.0, margin, end_distance=0.1) == 0.0


def test_low_confidence_slows_down_linearly() -> None:
    assert confidence_speed_limit(0.9, 1.0, 0.1, 0.5, 0.9) == 1.0
    assert confidence_speed_limit(0.5, 1.0, 0.1, 0.5, 0.9) == pytest.approx(0.1)
    assert confidence_speed_limit(0.7, 1.0, 0.1, 0.5, 0.9) == pytest.approx(0.55)
    assert confidence_speed_limit(math.nan, 1.0, 0.1, 0.5, 0.9) == 1.0
    assert allowed_speed(1.0, ALL_ON, confidence=0.7, confidence_threshold=0.5) == \
        pytest.approx(0.55)


def run_profile(caps, dt=0.01, v=1.0, settings=ALL_ON):
    reg = RegulatedSpeed(settings)
    out = [reg.step(Reference(v), cap, dt) for cap in caps]
    return np.array([r.v_d for r in out]), np.array([r.v_d_dot for r in out])


def test_the_profile_drops_at_once_and_comes_back_up_jerk_limited() -> None:
    dt = 0.01
    caps = [1.0] * 10 + [0.2] * 200 + [1.0] * 600
    v, a = run_profile(caps, dt)
    s = ALL_ON
    assert v[0] == 1.0
    fall = v[10:]
    # down at the rate limit 2 regulation_decel: 0.8 m/s in 0.8 s, then at the limit
    assert np.all(np.diff(fall[:100]) >= -2 * s.regulation_decel * dt - 1e-12)
    assert fall[78] > 0.2 + 1e-9 and fall[79] == pytest.approx(0.2)
    assert np.all(v[90:] <= np.array(caps[90:]) + 1e-12)  # never above the limit after
    rise_a = a[210:]
    assert rise_a.max() <= s.regulation_accel + 1e-12
    jerk = np.diff(rise_a)
    assert np.max(jerk[jerk > 0]) <= s.regulation_jerk * dt + 1e-12
    assert v[-1] == pytest.approx(1.0)
    # v_d_dot is the exact difference quotient: it integrates to v_d
    np.testing.assert_allclose(np.cumsum(a[1:] * dt), v[1:] - v[0], atol=1e-9)


def test_the_rise_jerk_is_bounded() -> None:
    dt = 0.01
    v, a = run_profile([0.0] * 5 + [1.0] * 400, dt)
    da = np.diff(a[5:])
    # the jerk limit on the way up; at the top the rate ends within sqrt(2 j v_step)
    assert np.max(da[da > 0]) <= ALL_ON.regulation_jerk * dt + 1e-12
    assert np.min(da) >= -math.sqrt(2 * ALL_ON.regulation_jerk * ALL_ON.regulation_accel * dt)
    assert a.max() <= ALL_ON.regulation_accel + 1e-12


def test_unregulated_is_the_profile_bit_for_bit() -> None:
    reg = RegulatedSpeed(ALL_ON)
    for ref in (Reference(0.5), Reference(0.3, 0.5), Reference(-0.4)):
        assert reg.step(ref, math.inf, 0.01) is ref
    v, _ = run_profile([0.2] * 50, v=-1.0)  # backwards: |v_d| regulated, sign kept
    assert v[-1] == pytest.approx(-0.2)


def line_loop(values, seconds, end_at=2.0, visible=1.5, *, end_hidden_from=math.inf,
              then=None):
    """
    Core supervisor and reference plant on the x axis; the tape ends at x = end_at.

    From ``end_hidden_from`` [s] on the detector no longer sees the end (range inf, the line
    still seen); ``then``: (sup, state, t0) to go on from.
    """
    sup, state, t0 = then or (ControllerSupervisor(PARAMETERS.build(values)),
                              np.array([0.0, 0.02, 0.0, 0.0, 0.0]), 0.0)
    plant = ReferencePlant(RobotParams())
    start = int(round(t0 / 0.01))
    for k in range(start, start + int(round(seconds / 0.01))):
        now = k * 0.01
        if k % 2 == 0:
            assert sup.on_odometry(now, state[3], state[4], now) is None
        if k % 10 == 0:
            x, y, yaw = state[:3]
            if x < end_at + 0.3:  # the tape under the camera
                assert sup.on_features(now, -y, -yaw, 1.0, now) is None
            ahead = end_at - x
            seen = ahead <= visible and now < end_hidden_from
            assert sup.on_tape_end(now, max(ahead, 0.0) if seen else math.inf,
                                   visible, now) is None
        r = sup.step(now)
        state = plant.step(state, *r.torques, 0.01)
    return sup, state


@pytest.mark.parametrize("v_d", [0.3, 1.0])
def test_the_robot_stops_at_the_tape_end_under_control(v_d) -> None:
    values = {"v_d": v_d, "regulate_tape_end": True, "mass": 5.0, "inertia": 0.5,
              "gamma": 0.5}
    sup, state = line_loop(values, 2.0 / v_d + 10.0)
    assert abs(state[0] - 2.0) < 0.05, state[0]
    assert -0.005 < state[3] < 0.02  # at rest, or creeping the last millimetres
    assert sup.mode == "control"  # a stop of the law, not the safety stop


def test_the_stop_at_the_tape_end_latches_until_released() -> None:
    # stopped at the end, the detector loses the end (range inf) but still sees the line:
    # the robot stays (it used to set off again, the end out of view)
    values = {"v_d": 0.5, "regulate_tape_end": True, "mass": 5.0, "inertia": 0.5,
              "gamma": 0.5}
    sup, state = line_loop(values, 10.0)
    stopped_at = state[0]
    assert abs(stopped_at - 2.0) < 0.05, stopped_at
    sup, state = line_loop(values, 10.0, end_hidden_from=0.0, then=(sup, state, 10.0))
    assert abs(state[0] - stopped_at) < 0.01, (stopped_at, state[0])
    assert abs(state[3]) < 0.01
    assert sup.mode == "control"
    # the operator's new start (the node's activate): it goes on along the visible line
    sup.release_tape_end()
    sup, state = line_loop(values, 3.0, end_hidden_from=0.0, then=(sup, state, 20.0))
    assert state[0] > stopped_at + 0.1, (stopped_at, state[0])


def test_a_reached_end_holds_the_profile_at_zero_through_restarts() -> None:
    reg = RegulatedSpeed(RegulationSettings(regulate_tape_end=True))
    ref = Reference(0.5)
    assert reg.step(ref, math.inf, 0.01).v_d == 0.5
    for _ in range(100):  # the end reached: down to zero at 2 regulation_decel
        out = reg.step(ref, 0.0, 0.01, end_reached=True)
    assert out.v_d == 0.0 and reg.stopped_at_end
    for _ in range(100):  # the end out of view, then a mode change (restart): still zero
        assert reg.step(ref, math.inf, 0.01).v_d == 0.0
    reg.restart()
    assert reg.step(ref, math.inf, 0.01) == Reference(0.0, 0.0)
    reg.release()
    assert not reg.stopped_at_end
    assert reg.step(ref, math.inf, 0.01) is ref


def test_without_the_flag_the_robot_passes_the_end() -> None:
    sup, state = line_loop({"v_d": 0.5, "mass": 5.0, "inertia": 0.5, "gamma": 0.5}, 10.0)
    assert state[0] > 2.2  # the old behaviour: the line lost, then the brake
    assert sup.mode == "brake"


@pytest.mark.parametrize("distance, visible", [(-1.0, 1.0), (math.nan, 1.0), (1.0, math.inf)])
def test_bad_tape_end_values_are_named_and_ignored(distance, visible) -> None:
    sup = ControllerSupervisor(PARAMETERS.build({"regulate_tape_end": True}))
    reason = sup.on_tape_end(0.0, distance, visible, 0.0)
    assert reason is not None and "tape end ignored" in reason


def test_no_tape_in_a_frame_is_no_fault_and_keeps_the_end_seen() -> None:
    # the detector's Range for a frame without tape: range NaN, max_range 0
    sup = ControllerSupervisor(PARAMETERS.build({"regulate_tape_end": True}))
    assert sup.on_tape_end(0.0, 0.3, 0.4, 0.0) is None
    assert sup.on_tape_end(0.1, math.nan, 0.0, 0.1) is None
    assert sup._tape_end == (0.0, 0.3, 0.4)
