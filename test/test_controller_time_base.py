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
The controller's /diagnostics on a clock that stops and on stamps from another clock.

Real ControllerNodes in an executor with real messages: when /clock stops, /diagnostics
goes on (steady clock) and says ERROR while the watchdog holds zero torque; a controller on
wall time fed odometry and frames stamped in sim seconds says "stamps from another clock:
set use_sim_time:=true" once in its log and as ERROR in /diagnostics.
"""
from __future__ import annotations

import re
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter

from _controller_helpers import TICK_NS, Driver, controller_rig, settle, tick, wait_for
from visionpf_ros import topics
from visionpf_ros.core.control.timebase import TimeBaseCheck, time_base_mismatch
from visionpf_ros.nodes.controller import ControllerNode

ERROR = DiagnosticStatus.ERROR
NAME = "controller: control"


class Listener:
    """A node collecting the controller's /diagnostics statuses (with their arrival time)."""

    def __init__(self, context) -> None:
        self.node = Node("time_base_diagnostics_listener", context=context)
        self.statuses: list[tuple[float, DiagnosticStatus]] = []
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on, 10)

    def _on(self, msg: DiagnosticArray) -> None:
        self.statuses += [(time.monotonic(), s) for s in msg.status if s.name == NAME]

    def since(self, t: float) -> list[DiagnosticStatus]:
        return [s for arrived, s in self.statuses if arrived > t]


@pytest.fixture
def rig(ros_module_context):
    yield from controller_rig(ros_module_context, driver_name="time_base_driver")


def test_diagnostics_go_on_and_say_error_while_the_clock_stands_still(rig, ros_module_context):
    executor, driver, make = rig
    listener = Listener(ros_module_context)
    executor.add_node(listener.node)
    try:
        node = make(clock_timeout=0.2)
        for k in range(1, 30):  # the clock runs: controlling
            driver.publish_odom(k * TICK_NS, 0.3, 0.0)
            if k % 10 == 1:
                driver.publish_features(k * TICK_NS, 0.2, 0.1)
            settle(executor, 0.0)
            tick(executor, driver, node, k * TICK_NS)
        stopped = time.monotonic()  # /clock stops here
        assert wait_for(executor, lambda: len(listener.since(stopped)) >= 3
                        and listener.since(stopped)[-1].level == ERROR, timeout=15.0), \
            [(s.level, s.message) for s in listener.since(stopped)]
        lost = listener.since(stopped)[-1]
        assert lost.message.startswith("the node's clock stands still (no /clock")
        assert {kv.key: kv.value for kv in lost.values}["clock"] == "lost"
        assert driver.states[-1]["clock_lost"] == 1.0 and driver.torques[-1] == (0.0, 0.0)
    finally:
        executor.remove_node(listener.node)
        listener.node.destroy_node()


def test_a_wall_time_controller_beside_the_simulator_names_the_clock(ros_context, capfd):
    from conftest import make_executor

    node = ControllerNode(context=ros_context, autostart=True, parameter_overrides=[
        Parameter("use_sim_time", value=False)])
    driver = Driver(ros_context, name="time_base_sim")
    listener = Listener(ros_context)
    executor = make_executor(ros_context)
    for n in (node, driver, listener.node):
        executor.add_node(n)
    sim_ns = [0]

    def feed() -> None:  # odometry and frames stamped in sim seconds, as sim_node's
        sim_ns[0] += TICK_NS
        driver.publish_odom(sim_ns[0], 0.3, 0.0)
        driver.publish_features(sim_ns[0], 0.2, 0.1)

    def error_seen() -> bool:
        return any(s.level == ERROR for s in listener.since(0.0))

    try:
        assert wait_for(executor, lambda: driver.odom_pub.get_subscription_count() >= 1
                        and driver.feat_pub.get_subscription_count() >= 1, timeout=10.0)
        end = time.monotonic() + 15.0
        while not error_seen() and time.monotonic() < end:
            feed()
            settle(executor, 0.02)
        assert error_seen(), [(s.level, s.message) for s in listener.since(0.0)]
        status = next(s for s in listener.since(0.0) if s.level == ERROR)
        assert status.message.startswith("stamps from another clock: set use_sim_time:=true")
        err = capfd.readouterr().err
        assert err.count("stamps from another clock: set use_sim_time:=true") == 1, err
        assert re.search(r"(odometry|line features) stamped 0\.0\d0 s, the node's clock reads "
                         r"1\d{9}\.\d{3} s: every message counts as stale", err), err
        assert all(tau == (0.0, 0.0) for tau in driver.torques)  # stale data: no motion
    finally:
        executor.shutdown(timeout_sec=1.0)
        for n in (node, driver, listener.node):
            n.destroy_node()


def test_the_time_base_verdict() -> None:
    wall = 1.766e9
    assert time_base_mismatch("odometry", 12.0, wall).startswith(
        "stamps from another clock: set use_sim_time:=true")
    assert time_base_mismatch("odometry", wall, 12.0).startswith(
        "stamps from another clock: set use_sim_time:=false")
    assert time_base_mismatch("odometry", wall - 86400.0, wall).startswith(
        "stamps from another clock: set use_sim_time to what the publishers use")
    # late, early or missing-clock cases are the gate's, not another time base
    for stamp, now in ((wall - 60.0, wall), (12.0, 3000.0), (wall, 0.0), (float("nan"), wall)):
        assert time_base_mismatch("odometry", stamp, now) is None
    check = TimeBaseCheck()
    assert check.check("odometry", 12.0, wall) is not None  # the mismatch begins: one line
    assert check.check("line features", 12.0, wall) is None  # still the same mismatch
    assert check.check("odometry", 12.0, wall) is None and check.problem is not None
    check.check("odometry", wall, wall)
    assert check.problem is not None  # the frames still are on another clock
    check.check("line features", wall, wall)
    assert check.problem is None
