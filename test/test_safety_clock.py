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
Issue 14, item 6: the torque stream must not stop silently.

With use_sim_time true and no /clock the controller published nothing (and a misleading
"features in the future" line); after a simulator restart it logged misleading ages. Now a
steady-clock watchdog publishes zero torque every control period while the node's clock
stands still, says so once, and hands back to the control periods when the clock runs; a
clock that jumps back drops the old data at once, with one clear line.
"""
from __future__ import annotations

import re
import time

import pytest

from _controller_helpers import TICK_NS, controller_rig, settle, tick, wait_for
from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor


@pytest.fixture
def rig(ros_module_context):
    yield from controller_rig(ros_module_context, driver_name="clock_driver")


def test_watchdog_core_needs_two_silent_checks_and_hands_back() -> None:
    sup = ControllerSupervisor(PARAMETERS.build({"clock_timeout": 0.5}))
    assert sup.watchdog(100.0) is None          # the first call starts the watch
    assert sup.watchdog(100.4) is None
    assert sup.watchdog(100.6) is None          # silent, but once: a stall of the process
    sup.on_clock(100.61)                        # a /clock message: alive
    assert sup.watchdog(100.62) is None and sup.watchdog(101.2) is None
    r = sup.watchdog(101.3)                     # silent on two checks in a row
    assert r.torques == (0.0, 0.0) and r.state["clock_lost"] == 1.0 and sup.clock_lost
    assert r.state["stale_odometry"] == 1.0 and r.unsafe_reason == "the node's clock stands still"
    assert r.notices[0].text.startswith("the node's clock has not advanced for 0.69 s of wall "
                                        "time (no /clock: with use_sim_time true, is the "
                                        "simulator running?): publishing zero torque every "
                                        "0.01 s on the wall clock")
    assert sup.watchdog(101.31).notices == ()   # said once
    r = sup.step(0.01, wall=101.32)
    assert r.notices[0].text == "the node's clock runs again (t = 0.010 s)"
    assert not sup.clock_lost and sup.watchdog(101.33) is None


def test_no_clock_at_all_still_gives_a_zero_torque_stream(rig, capfd) -> None:
    executor, driver, make = rig
    node = make(clock_timeout=0.2)
    start = time.monotonic()
    assert wait_for(executor, lambda: len(driver.torques) >= 20, timeout=5.0)
    elapsed = time.monotonic() - start
    assert all(tau == (0.0, 0.0) for tau in driver.torques)
    assert driver.states[-1]["clock_lost"] == 1.0 and driver.states[-1]["active"] == 0.0
    # about one per control period of wall time once the watchdog took over (>= 0.2 s)
    assert 0.2 + 20 * 0.01 * 0.5 < elapsed < 0.2 + 20 * 0.01 * 4 + 1.0
    # the clock starts: the control periods take over, the watchdog stops
    for k in range(1, 12):
        ns = k * TICK_NS
        driver.publish_odom(ns, 0.3, 0.0)
        if k % 10 == 0 or k == 1:
            driver.publish_features(ns, 0.2, 0.1)
        settle(executor, 0.0)
        tick(executor, driver, node, ns)
    assert driver.states[-1]["active"] == 1.0 and driver.states[-1]["clock_lost"] == 0.0
    n = len(driver.torques)
    settle(executor, 0.1)  # < clock_timeout: nothing from the watchdog
    assert len(driver.torques) == n
    err = capfd.readouterr().err
    assert err.count("the node's clock has not advanced") == 1
    assert err.count("the node's clock runs again") == 1
    assert "in the future" not in err


def test_future_stamps_with_no_clock_name_the_missing_clock() -> None:
    sup = ControllerSupervisor(PARAMETERS.build())
    reason = sup.on_features(1.7e9, 0.2, 0.1, 1.0, 0.0)
    assert reason.endswith("in the future: ignored (the node's clock reads 0: no /clock "
                           "received yet (use_sim_time true without a simulator?))")


def test_simulator_restart_drops_old_data_with_one_clear_line(rig, capfd) -> None:
    executor, driver, make = rig
    node = make()
    for k in range(10, 31):
        ns = k * TICK_NS
        driver.publish_odom(ns, 0.3, 0.0)
        if k % 10 == 0:
            driver.publish_features(ns, 0.2, 0.1)
        settle(executor, 0.0)
        tick(executor, driver, node, ns)
    # the new simulator: /clock from 0, new odometry and frames
    driver.publish_clock(0)
    settle(executor, 0.02)
    for k in range(1, 12):
        ns = k * TICK_NS
        driver.publish_odom(ns - TICK_NS, 0.0, 0.0)
        if k == 1:
            driver.publish_features(0, 0.2, 0.1)
        settle(executor, 0.0)
        tick(executor, driver, node, ns)
    s = driver.states[-1]
    assert s["active"] == 1.0 and s["odometry_age"] < 0.02
    err = capfd.readouterr().err
    assert len(re.findall(r"clock jumped backwards \(0\.300 -> 0\.0[01]0 s; simulator "
                          r"restarted\?\)", err)) == 1
    assert "went backwards" not in err and "older than the last frame" not in err
