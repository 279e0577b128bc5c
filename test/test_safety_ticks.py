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
Issue 14, item 12: ticks skipped under load.

The figures come from ``bench/bench_controller.py --load N`` (docs/controller.md,
"Reliability"); timing cannot be asserted on a shared machine. What is tested: the
controller's ``--priority N`` puts the process under SCHED_FIFO (or says why not) and it
still publishes one torque per tick.
"""
from __future__ import annotations

import os
import time

import pytest
from std_msgs.msg import Float64MultiArray

from _polling import exited, wait_until
from conftest import make_executor
from test_controller_main import start, stop


@pytest.mark.slow
def test_priority_option_runs_the_controller_under_sched_fifo(ros_context, tmp_path) -> None:
    from rclpy.node import Node

    observer = Node("priority_observer", context=ros_context)
    arrivals: list[float] = []
    observer.create_subscription(Float64MultiArray, "/wheel_torques",
                                 lambda _m: arrivals.append(time.monotonic()), 100)
    spinner = make_executor(ros_context)
    spinner.add_node(observer)
    log = tmp_path / "controller.log"
    proc = start("--priority", "5", "--autostart", "--ros-args", "-p", "use_sim_time:=false",
                 log=log)
    try:
        wait_until(lambda: len(arrivals) >= 50, 30.0, spin=spinner, period=0.05,
                   abort=exited(proc), what="50 /wheel_torques",
                   detail=lambda: log.read_text()[-2000:])
        policy = os.sched_getscheduler(proc.pid)
        text = log.read_text()
        if "not applied" in text:  # no CAP_SYS_NICE here: normal scheduling, said once
            assert policy == os.SCHED_OTHER and text.count("--priority 5 not applied") == 1
        else:
            assert policy == os.SCHED_FIFO and os.sched_getparam(proc.pid).sched_priority == 5
    finally:
        code = stop(proc)
        spinner.shutdown(timeout_sec=1.0)
        observer.destroy_node()
    assert code in (0, -2), log.read_text()[-2000:]


def test_priority_out_of_range_is_refused(tmp_path) -> None:
    log = tmp_path / "controller.log"
    proc = start("--priority", "100", "--ros-args", "-p", "use_sim_time:=false", log=log)
    assert proc.wait(timeout=60) == 2
    assert "argument --priority: invalid choice: 100" in log.read_text()
