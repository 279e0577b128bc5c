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

"""What every node's ``main()`` does the same way: init, build, spin, stop cleanly."""
from __future__ import annotations

import contextlib
import signal
import sys
import time
from typing import Any, Callable, Optional, Sequence

import rclpy
import rclpy.signals
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from visionpf_ros.nodes import ros_arguments

CONFIGURATION_ERRORS = (ValueError, InvalidParameterValueException, InvalidParameterTypeException)
# the middleware's loggers: ``--log-level debug`` (``log_level:=debug``) is for the package's
# nodes; these stay at info unless named (``--log-level rcl:=debug``)
MIDDLEWARE_LOGGERS = ("rcl", "rcl_lifecycle", "rmw_fastrtps_cpp", "rmw_fastrtps_shared_cpp",
                      "rmw_cyclonedds_cpp", "rmw_dds_common")


def run_node(make_node: Callable[[], Node], name: str, args: Optional[Sequence[str]] = None,
             spin: Optional[Callable[[Node, "SignalStop"], Optional[int]]] = None,
             configuration_errors: tuple[type[BaseException], ...] = ()) -> int:
    """
    Run one node until Ctrl-C, SIGTERM or shutdown; returns the process exit code.

    A node that cannot be built from its parameters logs why and returns 1 (no traceback);
    ROS arguments rclpy cannot parse (a parameter file that is not YAML) give one line and 2.
    ``spin(node, stop)`` must return once ``stop.requested``; it defaults to a
    SingleThreadedExecutor in bounded ``spin_once`` calls, and may return an exit code.

    Signals only set a flag (:class:`SignalStop`) that the spin loop polls, also while the
    node is destroyed: a second SIGINT, as ``ros2 launch`` forwards when its stdin is no
    terminal, neither interrupts the shutdown nor prints a traceback. rclpy's own handlers
    (which shut the context down from the signal, racing the node's start and close) are
    not installed. After the node is gone, further signals are ignored until exit.
    """
    if bad_ros_arguments(name, args):
        return ros_arguments.BAD_ARGUMENTS
    code: Optional[int] = 0
    with SignalStop() as stop:
        rclpy.init(args=None if args is None else list(args),
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        quiet_middleware_debug()
        node: Optional[Node] = None
        try:
            try:
                node = make_node()
            except CONFIGURATION_ERRORS + tuple(configuration_errors) as exc:
                rclpy.logging.get_logger(name).error(f"bad parameters: {exc}")
                return 1
            code = (spin or spin_until_stopped)(node, stop)
        except ExternalShutdownException:
            pass
        except Exception:  # noqa: BLE001
            if rclpy.ok():
                raise
            # The context was shut down (e.g. by rclpy.shutdown from another thread) while
            # the executor was building its wait set: RCLError or a pybind11 error, a stop.
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    # A duplicate signal during the interpreter's teardown (which resets Python's handlers
    # to the default) would still turn the exit status into -2.
    for signum in SignalStop.SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    return code or 0


def bad_ros_arguments(name: str, args: Optional[Sequence[str]] = None) -> bool:
    """Print one line and return True if rclpy cannot start a node with ``args`` (or argv)."""
    found = ros_arguments.problem(sys.argv if args is None else args)
    if found is not None:
        print(f"{name}: {found}", file=sys.stderr, flush=True)
    return found is not None


def quiet_middleware_debug() -> None:
    """
    Keep rcl's and the rmw's loggers at info when the default level is debug.

    ``--log-level debug`` sets rcl's default level: rcl alone then logs thousands of lines a
    second, drowning the nodes' own. A level given for one of them by name is kept.
    """
    from rclpy.logging import (LoggingSeverity, get_logger_effective_level,
                               get_logger_level, set_logger_level)

    for name in MIDDLEWARE_LOGGERS:
        if (get_logger_level(name) == LoggingSeverity.UNSET
                and get_logger_effective_level(name) == LoggingSeverity.DEBUG):
            set_logger_level(name, LoggingSeverity.INFO)


def spin_until_stopped(node: Node, stop: "SignalStop") -> int:
    """Spin ``node`` on a SingleThreadedExecutor until a signal or a shutdown."""
    executor = make_executor("single", node.context)
    executor.add_node(node)
    try:
        spin_until(executor, lambda: stop.requested, context=node.context)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
    return 0


def spin_until_done(done: Callable[[Node], bool], drain: float = 0.0
                    ) -> Callable[[Node, "SignalStop"], int]:
    """
    Return a ``run_node`` spin: until ``done(node)`` or a stop, then ``drain`` s more.

    The drain lets the final messages reach late subscribers.
    """
    def spin(node: Node, stop: "SignalStop") -> int:
        executor = make_executor("single", node.context)
        executor.add_node(node)
        try:
            spin_until(executor, lambda: done(node) or stop.requested, context=node.context)
            if not stop.requested and drain > 0.0:
                spin_until(executor, lambda: stop.requested, drain, context=node.context)
        finally:
            executor.shutdown(timeout_sec=1.0)
        return 0

    return spin


# ---- executors and stopping, shared by the nodes' main(), the bring-up and the experiment --
EXECUTORS = ("events", "single")
# rclpy's EventsExecutor dispatches callbacks without rebuilding a wait set each time: about
# 2-6x faster lockstep than the SingleThreadedExecutor here (bench/bench_sim.py, experiment).
DEFAULT_EXECUTOR = "events"


def make_executor(kind: str, context: Optional["rclpy.context.Context"] = None) -> Any:
    """Make an executor on ``context``: "events" (rclpy.experimental.EventsExecutor), "single"."""
    if kind == "events":
        from rclpy.experimental.events_executor import EventsExecutor

        # it calls faulthandler.enable() on sys.stderr, which fails where stderr is
        # captured without a file descriptor (pytest, some IDEs)
        with contextlib.redirect_stderr(sys.__stderr__):
            return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")


def spin_until(executor: Any, done: Callable[[], bool], timeout: Optional[float] = None,
               context: Optional["rclpy.context.Context"] = None,
               on_spin: Optional[Callable[[], None]] = None, period: float = 0.05,
               wake: Optional["rclpy.task.Future"] = None) -> bool:
    """
    Spin in bounded ``spin_once`` calls until ``done()`` or a stop.

    True once ``done()``; False when the context shuts down or ``timeout`` wall seconds pass.

    ``EventsExecutor.spin()`` busy-waits on a core and never sees SIGINT (rclpy 7.1.6);
    bounded spin_once calls do neither, for both executors.

    ``wake``: a Future that completes when ``done()`` may have turned True (the simulator's
    ``finished_future``). Then each step dispatches every event of up to ``period`` wall
    seconds in the executor's own loop (:class:`Bursts`), returning at once when ``wake``
    completes: ``done()``, the deadline and ``on_spin`` are checked once per step instead of
    once per event (~1400 events per sim second in the experiment).
    """
    deadline = None if timeout is None else time.monotonic() + timeout
    ok = (lambda: rclpy.ok(context=context))
    bursts = None if wake is None else Bursts(executor, wake, period)
    try:
        while ok():
            if done():
                return True
            if deadline is not None and time.monotonic() >= deadline:
                return False
            if bursts is None:
                executor.spin_once(timeout_sec=period)
            else:
                bursts.spin()
            if on_spin is not None:
                on_spin()
        return done()
    finally:
        if bursts is not None:
            bursts.close()


class Bursts:
    """
    Spin the executor's own loop for ``period`` wall seconds or until ``wake`` completes.

    ``spin_until_future_complete``'s timeout bounds only a wait for the next event, and a
    lockstep system always has one: a steady timer on the executor's first node completes each
    burst's Future after ``period`` (without a node: plain ``spin_once`` calls).
    """

    def __init__(self, executor: Any, wake: "rclpy.task.Future", period: float) -> None:
        from rclpy.clock import Clock, ClockType
        from rclpy.task import Future

        self._executor, self._wake, self._period = executor, wake, period
        self._new_future = Future
        self._burst = Future()
        nodes = executor.get_nodes()
        self._node = nodes[0] if nodes else None
        self._timer = None if self._node is None else self._node.create_timer(
            period, self._end, clock=Clock(clock_type=ClockType.STEADY_TIME))
        wake.add_done_callback(lambda _future: self._end())

    def _end(self) -> None:
        if not self._burst.done():
            self._burst.set_result(True)

    def spin(self) -> None:
        """Dispatch events for up to ``period`` wall s, less if ``wake`` completes."""
        if self._timer is None or self._wake.done():
            self._executor.spin_once(timeout_sec=self._period)
            return
        self._burst = self._new_future()
        self._executor.spin_until_future_complete(self._burst, timeout_sec=self._period)

    def close(self) -> None:
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None


class SignalStop:
    """
    While entered, SIGINT and SIGTERM set a flag instead of raising.

    Idempotent: a second signal, as ``ros2 launch`` forwards when its stdin is no terminal,
    changes nothing.

    Raising KeyboardInterrupt inside an executor surfaces as a pybind11 RuntimeError; a
    flag that the spin loop polls stops cleanly. The previous handlers come back on exit.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: Optional[int] = None
        self._previous: dict[int, Any] = {}

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def _handle(self, signum: int, _frame: Any) -> None:
        if self.signum is None:
            self.signum = signum

    def __enter__(self) -> "SignalStop":
        self._previous = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous = {}
