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


"""The supervisor's modes: the transition table, the machine, and the supervisor on it."""
from __future__ import annotations

import math

import pytest

from visionpf_ros.core.control.modes import (TRANSITIONS, IllegalTransition, ModeEvent,
                                             ModeMachine, SupervisorMode)
from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor

T = 0.01


def test_every_event_can_come_in_every_mode_and_none_leads_back_to_start() -> None:
    assert set(TRANSITIONS) == {(m, e) for m in SupervisorMode for e in ModeEvent}
    assert SupervisorMode.START not in TRANSITIONS.values()
    for mode in SupervisorMode:
        assert TRANSITIONS[(mode, ModeEvent.DATA_FRESH)] is SupervisorMode.CONTROL
        assert TRANSITIONS[(mode, ModeEvent.FEATURES_STALE)] is SupervisorMode.BRAKE
        assert TRANSITIONS[(mode, ModeEvent.UNSAFE)] is SupervisorMode.ZERO
        assert TRANSITIONS[(mode, ModeEvent.CLOCK_LOST)] is SupervisorMode.ZERO


def test_modes_compare_equal_to_their_names() -> None:
    assert SupervisorMode.BRAKE == "brake" and SupervisorMode("zero") is SupervisorMode.ZERO
    assert [m.value for m in SupervisorMode] == ["start", "control", "brake", "zero"]


def test_the_machine_follows_the_table_and_says_when_the_mode_changed() -> None:
    machine = ModeMachine()
    assert machine.mode is SupervisorMode.START
    assert machine.fire(ModeEvent.UNSAFE) and machine.mode is SupervisorMode.ZERO
    assert not machine.fire(ModeEvent.CLOCK_LOST) and machine.mode is SupervisorMode.ZERO
    assert machine.fire(ModeEvent.DATA_FRESH) and machine.mode is SupervisorMode.CONTROL
    assert not machine.fire(ModeEvent.DATA_FRESH)
    assert machine.fire(ModeEvent.FEATURES_STALE) and machine.mode is SupervisorMode.BRAKE


def test_an_illegal_transition_raises_and_leaves_the_mode() -> None:
    no_brake_from_zero = {k: v for k, v in TRANSITIONS.items()
                          if k != (SupervisorMode.ZERO, ModeEvent.FEATURES_STALE)}
    machine = ModeMachine(no_brake_from_zero)
    machine.fire(ModeEvent.UNSAFE)
    with pytest.raises(IllegalTransition, match="from mode 'zero' on <ModeEvent.FEATURES_STALE"):
        machine.fire(ModeEvent.FEATURES_STALE)
    assert machine.mode is SupervisorMode.ZERO
    with pytest.raises(IllegalTransition):  # a mode where an event belongs
        ModeMachine().fire(SupervisorMode.BRAKE)


def test_an_illegal_transition_in_the_supervisor_escapes_step() -> None:
    """A programming error in the modes is raised, not taken for bad numbers (zero torque)."""
    without_control = {k: v for k, v in TRANSITIONS.items() if k[1] is not ModeEvent.DATA_FRESH}
    sup = ControllerSupervisor(PARAMETERS.build(), transitions=without_control)
    assert sup.step(T).torques == (0.0, 0.0)  # no data yet: START -> ZERO is in the table
    assert sup.on_odometry(2 * T, 0.3, 0.0, 2 * T) is None
    assert sup.on_features(2 * T, 0.2, 0.1, 1.0, 2 * T) is None
    with pytest.raises(IllegalTransition, match="from mode 'zero' on <ModeEvent.DATA_FRESH"):
        sup.step(2 * T)


def test_the_supervisor_goes_through_the_modes_it_reports() -> None:
    sup = ControllerSupervisor(PARAMETERS.build({"feature_timeout": 0.1}))
    seen = [sup.mode]
    for k in range(1, 60):
        now = k * T
        if k >= 5:
            assert sup.on_odometry(now, 0.3, 0.0, now) is None
        if 10 <= k <= 20:
            assert sup.on_features(now, 0.2, 0.1, 1.0, now) is None
        r = sup.step(now)
        if sup.mode != seen[-1]:
            seen.append(sup.mode)
        assert isinstance(sup.mode, SupervisorMode)
        assert (sup.mode is SupervisorMode.CONTROL) == (r.state["active"] == 1.0)
        assert (sup.mode is SupervisorMode.BRAKE) == (r.state["braking"] == 1.0)
    # no data: zero; odometry before the first frame: hold at rest; frames: control; the
    # frames stop: the controlled stop
    assert seen == ["start", "zero", "brake", "control", "brake"]
    assert math.isfinite(r.torques[0])
