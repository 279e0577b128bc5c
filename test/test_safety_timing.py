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
Issue 14, item 7.

The law integrates over the measured interval, bounded; periods the node cannot keep are
rejected.

ControllerSupervisor without DDS; the adaptation rates are read off two supervisors fed the
same data, one stepped with a late tick.
"""
from __future__ import annotations

import math

import pytest

from visionpf_ros.core.control.supervisor import (MAX_STEP_RATIO, PARAMETERS, ControllerSupervisor,
                                                  SupervisorSettings)

T = 0.01


def fed(**values) -> ControllerSupervisor:
    """Build a supervisor with odometry and a frame at 0.1 s (nothing stale before 0.2 s)."""
    sup = ControllerSupervisor(PARAMETERS.build(values))
    assert sup.on_odometry(0.1, 0.4, 0.05, 0.1) is None
    assert sup.on_features(0.1, 0.3, 0.2, 1.0, 0.1) is None
    return sup


def gamma_after(sup: ControllerSupervisor, times: list[float]) -> float:
    for now in times:
        r = sup.step(now)
        assert r.state["active"] == 1.0
    return sup.controller.estimates.gamma


def test_lockstep_intervals_integrate_with_control_period_bit_for_bit() -> None:
    """Keep the step T exactly, though k T - (k - 1) T is not T in floating point."""
    sup = fed()
    steps = [sup.step(k * 1e7 * 1e-9).state["dt"] for k in range(11, 60)]  # as the node does
    assert all(dt == T for dt in steps)  # == on floats: bit-identical
    assert any((k * 1e7 * 1e-9) - ((k - 1) * 1e7 * 1e-9) != T for k in range(11, 60))


def test_a_late_tick_integrates_over_the_measured_interval() -> None:
    """Before the fix every tick integrated over control_period: late ticks adapted too slowly."""
    on_time, late = fed(), fed()
    g0 = gamma_after(on_time, [0.11])
    assert gamma_after(late, [0.11]) == g0
    rate = None
    for sup, later in ((on_time, 0.12), (late, 0.125)):  # same data, one tick 15 ms late
        r = sup.step(later)
        if sup is late:
            assert r.state["dt"] == pytest.approx(0.015)
            late_change = sup.controller.estimates.gamma - g0
        else:
            rate = (sup.controller.estimates.gamma - g0) / T
    assert late_change == pytest.approx(rate * 0.015, rel=0.05)


def test_the_integration_step_is_bounded_and_late_ticks_are_reported() -> None:
    sup = fed()
    sup.step(0.11)
    r = sup.step(0.16)  # 50 ms: a stall
    assert r.state["dt"] == MAX_STEP_RATIO * T
    (notice,) = r.notices
    assert notice.throttled and notice.text == ("control period late: 0.0500 s since the last "
                                                "one (control_period 0.01 s); integrating over "
                                                "0.0200 s")
    assert sup.step(0.17).notices == ()


def test_periods_the_node_cannot_keep_are_rejected() -> None:
    """control_period:=0.0001 was accepted while the ticks came every 0.4 ms."""
    with pytest.raises(ValueError, match=r"control_period: must be in \[0.002, 1"):
        PARAMETERS.build({"control_period": 0.0001})
    assert PARAMETERS.build({"control_period": 0.002}).settings.control_period == 0.002


def test_a_repeated_time_does_not_integrate() -> None:
    sup = fed()
    sup.step(0.11)
    before = sup.controller.estimates
    r = sup.step(0.11)
    assert r.state["dt"] == 0.0 and r.state["adapting"] == 0.0
    assert sup.controller.estimates == before and all(math.isfinite(x) for x in r.torques)


def test_settings_defaults_match_the_specs() -> None:
    assert PARAMETERS.build().settings == SupervisorSettings()
