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
What a real-time node needs besides its job: process options, and a watch on its clock.

``--executor single|events`` selects the SingleThreadedExecutor or
rclpy.experimental.EventsExecutor (lower timer jitter and CPU, bench/bench_controller.py).
``--priority N`` (1-99) runs the process, and the DDS threads it starts, under SCHED_FIFO
priority N: ticks on time under CPU load (needs CAP_SYS_NICE; docs/controller.md,
"Reliability"). ``--autostart`` configures and activates a managed node at start-up.

:class:`ControlTimers`: the control timer on the node's clock and a watch on that clock (a
steady timer and, under ``use_sim_time``, the arrivals of ``/clock``): the node sees its clock
stand still (its core decides what to do).
"""
from __future__ import annotations

import argparse
import os
import sys
from functools import partial
from typing import Callable, Optional, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock as ClockMsg

from visionpf_ros import topics
from visionpf_ros.nodes.ros_arguments import BAD_ARGUMENTS
from visionpf_ros.nodes.runner import (SignalStop, bad_ros_arguments, make_executor, run_node,
                                       spin_until)


def main(make_node: Callable[..., Node], name: str, description: str,
         args: Optional[Sequence[str]] = None, managed: bool = False) -> int:
    """
    Run ``name [--executor single|events] [--priority N] [--autostart] --ros-args ...``.

    ``managed``: the node is a lifecycle node that takes ``autostart=`` (``--autostart``).
    """
    argv = list(sys.argv if args is None else args)
    if bad_ros_arguments(name, argv):  # before argparse, which needs rclpy to remove them
        return BAD_ARGUMENTS
    arguments = parser(name, description)
    if managed:
        arguments.add_argument("--autostart", action="store_true",
                               help="configure and activate at start-up (default: wait, "
                                    "unconfigured, for `ros2 lifecycle set` or a launch "
                                    "file's transitions)")
    options = parse(arguments, argv)
    if managed:
        make_node = partial(make_node, autostart=options.autostart)
    return run_node(make_node, name, argv, spin_in(options.executor))


def parser(prog: str, description: str) -> argparse.ArgumentParser:
    """Return an argument parser with ``--executor`` and ``--priority``."""
    result = argparse.ArgumentParser(prog=prog, description=description)
    result.add_argument("--executor", choices=("single", "events"), default="single",
                        help="executor to spin the node in (default: SingleThreadedExecutor)")
    result.add_argument("--priority", type=int, default=0, choices=range(0, 100),
                        metavar="N", help="SCHED_FIFO priority 1-99 (default 0: normal)")
    return result


def parse(arguments: argparse.ArgumentParser, argv: Sequence[str]) -> argparse.Namespace:
    """Parse ``argv`` (without its ROS arguments) and apply ``--priority``."""
    options = arguments.parse_args(remove_ros_args(list(argv))[1:])
    if options.priority:
        set_fifo_priority(options.priority, arguments.prog)
    return options


def set_fifo_priority(priority: int, prog: str) -> None:
    """SCHED_FIFO for this thread and the threads started after it (rclpy's, DDS's)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as err:
        print(f"{prog}: --priority {priority} not applied ({err}; needs CAP_SYS_NICE): "
              "normal scheduling", file=sys.stderr, flush=True)


def spin_in(kind: str) -> Callable[[Node, SignalStop], int]:
    """Return a ``run_node`` spin function on an executor of ``kind`` (runner.EXECUTORS)."""
    def spin(node: Node, stop: SignalStop) -> int:
        executor = make_executor(kind, node.context)
        executor.add_node(node)
        try:
            spin_until(executor, lambda: stop.requested, context=node.context, period=0.1)
        finally:
            executor.remove_node(node)
            executor.shutdown(timeout_sec=1.0)
        return 0

    return spin


class ControlTimers:
    """
    A control loop's timers: ``on_tick()`` every ``period`` of the node's clock, and a watch.

    The watch: ``on_watch()`` every ``period`` steady seconds and ``on_clock()`` at each
    /clock (under ``use_sim_time``), so that the node sees its clock stand still.
    """

    def __init__(self, node: Node, period: float, on_tick: Callable[[], None],
                 on_watch: Callable[[], None], on_clock: Callable[[], None]) -> None:
        self._node = node
        self._callbacks = (on_tick, on_watch)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timers: tuple = ()
        self.restart(period)
        self._sub = None
        if node.get_parameter("use_sim_time").value:
            best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
            # any QoS matches; raw: only the arrival counts, nothing decodes the message
            self._sub = node.create_subscription(ClockMsg, topics.CLOCK, lambda _msg: on_clock(),
                                                 best_effort, raw=True)

    def restart(self, period: float) -> None:
        """Tick every ``period`` from now."""
        for timer in self._timers:
            self._node.destroy_timer(timer)
        on_tick, on_watch = self._callbacks
        self._timers = (self._node.create_timer(period, on_tick),
                        self._node.create_timer(period, on_watch, clock=self._steady))

    def destroy(self) -> None:
        """Stop both timers and the watch of /clock."""
        for timer in self._timers:
            self._node.destroy_timer(timer)
        if self._sub is not None:
            self._node.destroy_subscription(self._sub)
