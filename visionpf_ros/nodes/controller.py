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
Controller node: wheel torques at 100 Hz from line features and odometry.

The paper's closed loop: the camera's line features fused with odometry.

A thin shell over the ROS-free ``ControllerSupervisor``
(``visionpf_ros/core/control/supervisor.py``: input gating, data-age watchdog, controlled stop,
the law, the feature predictor, the speed profile, the clock watchdog). This module converts
messages, declares the parameters
(``supervisor.PARAMETERS``) and, while the managed node is active, publishes exactly one
``wheel_torques`` per timer tick (the lockstep simulator waits for it). A second timer, on the
steady clock, asks the supervisor's clock watchdog every control period; while the node's clock
stands still (no /clock) it publishes what the watchdog returns (zero torque), so the torque
stream never stops while active. Its health goes to ``/diagnostics``.

    ros2 run visionpf_ros controller --ros-args --params-file config/paper.yaml
    ros2 lifecycle set /controller configure && ros2 lifecycle set /controller activate
    ros2 run visionpf_ros controller --autostart --ros-args ...   # both at start-up

Topics and parameters: docs/controller.md.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from functools import partial
from typing import Any

from geometry_msgs.msg import PointStamped, TwistStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from visionpf_ros import topics
from visionpf_ros.core.control.supervisor import (PARAMETERS, STATE_NAMES, ControllerSupervisor,
                                                  StepResult, SupervisorConfig)
from visionpf_ros.core.monitoring.health import RateTracker, Status, controller_status
from visionpf_ros.nodes.diagnostics import NodeDiagnostics, hardware_id, status_name
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.nodes.runner import SignalStop, make_executor, run_node, spin_until

NODE_NAME = "controller"
WARN_PERIOD = 2.0  # [s] throttle of repeated warnings


def _seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


class ControllerNode(LifecycleNode):
    """
    A managed (lifecycle) node: torques only while active.

    unconfigured: parameters declared, nothing subscribed or published (but /diagnostics);
    configure: the supervisor is built, odometry and features are subscribed;
    activate: the torque, cmd_vel and state publishers (created on the first activation,
    so that the lockstep simulator, which starts once ``wheel_torques`` has a publisher,
    starts with an active controller) and the control timer; deactivate: the timer stops and
    one zero torque (and zero cmd_vel) is published, so that a motor driver holding the last
    command stops; cleanup: subscriptions, publishers and the supervisor (its estimates) go.
    ``autostart=True`` configures and activates at once (``controller --autostart``).
    """

    def __init__(self, autostart: bool = False, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("node_name", NODE_NAME)
        super().__init__(**node_kwargs)
        # a bad start-up value raises ValueError naming the field (run_node reports it)
        self._params = NodeParameters(self, PARAMETERS, self._on_change)
        self._supervisor: ControllerSupervisor | None = None
        self._subs: list[Any] = []
        self._torque_pub = self._cmd_vel_pub = self._state_pub = None
        self._timer = self._watchdog = None
        self._clock_sub = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._lifecycle = "unconfigured"
        # health: O(1) counters per tick, read by the 1 Hz diagnostics timer
        self._ticks = RateTracker()
        self._saturated = self._adapting = 0
        self._diagnostics = NodeDiagnostics(self, self._health)
        if autostart:
            self.trigger_configure()
            self.trigger_activate()

    @property
    def supervisor(self) -> ControllerSupervisor:
        """Return the core behind the node (read-only, for tests and benchmarks; configured)."""
        if self._supervisor is None:
            raise RuntimeError("the controller is not configured")
        return self._supervisor

    @property
    def lifecycle_state(self) -> str:
        """unconfigured, inactive, active or finalized."""
        return self._lifecycle

    # --- lifecycle -----------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        config: SupervisorConfig = self._params.config
        self._supervisor = ControllerSupervisor(config)
        if config.settings.feature_input == "curve":  # rho, theta and the path's curvature
            features = self.create_subscription(TwistWithCovarianceStamped, topics.CURVE_FEATURES,
                                                self._on_curve_features, 10)
        else:
            features = self.create_subscription(PointStamped, topics.LINE_FEATURES,
                                                self._on_features, 10)
        self._subs = [features,
                      self.create_subscription(Odometry, topics.ODOM, self._on_odometry, 10)]
        law, profile = config.controller, config.profile
        self.get_logger().info(
            f"controller configured: mode {law.mode.value}, v_d {profile.v_d} m/s "
            f"({profile.kind.value}), T_control {config.settings.control_period} s, "
            f"nominal m {law.robot.mass} kg, I {law.robot.inertia} kg m^2, "
            f"gamma {law.gamma} 1/m")
        self._lifecycle = "inactive"
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._torque_pub is None:
            self._torque_pub = self.create_publisher(Float64MultiArray, topics.WHEEL_TORQUES, 10)
            self._cmd_vel_pub = self.create_publisher(TwistStamped, topics.CMD_VEL, 10)
            self._state_pub = self.create_publisher(JointState, topics.CONTROLLER_STATE, 10)
        period = self.supervisor.settings.control_period
        self._timer = self.create_timer(period, self._on_timer)
        # the clock watchdog: a steady timer, and the arrivals of /clock (any QoS matches)
        self._watchdog = self.create_timer(period, self._on_watchdog, clock=self._steady)
        if self.get_parameter("use_sim_time").value:
            best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
            self._clock_sub = self.create_subscription(ClockMsg, topics.CLOCK, self._on_clock,
                                                       best_effort)
        self._lifecycle = "active"
        self.get_logger().info("controller active: publishing torques")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop()
        self._lifecycle = "inactive"
        self.get_logger().info("controller inactive: zero torque published, timer stopped")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._lifecycle = "unconfigured"
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop()
        self._release()
        self._lifecycle = "finalized"
        return TransitionCallbackReturn.SUCCESS

    def _stop(self) -> None:
        """Stop the timers; a zero torque (and cmd_vel) if they were running."""
        if self._timer is None:
            return
        for timer in (self._timer, self._watchdog):
            timer.cancel()
            self.destroy_timer(timer)
        self._timer = self._watchdog = None
        if self._clock_sub is not None:
            self.destroy_subscription(self._clock_sub)
            self._clock_sub = None
        stamp = self.get_clock().now().to_msg()
        self._torque_pub.publish(Float64MultiArray(data=[0.0, 0.0]))
        if self._supervisor is not None and self._supervisor.is_kinematic:
            self._publish_cmd(stamp, (0.0, 0.0))

    def _release(self) -> None:
        for sub in self._subs:
            self.destroy_subscription(sub)
        for pub in (self._torque_pub, self._cmd_vel_pub, self._state_pub):
            if pub is not None:
                self.destroy_publisher(pub)
        self._subs = []
        self._torque_pub = self._cmd_vel_pub = self._state_pub = None
        self._supervisor = None

    def _on_change(self, config: SupervisorConfig, _changed: frozenset[str]) -> None:
        if self._supervisor is None:
            return  # applied at the next configure
        period = self._supervisor.settings.control_period
        if self._supervisor.reconfigure(config):
            self.get_logger().info(f"controller reconfigured: mode {config.controller.mode.value}")
        if config.settings.control_period != period and self._timer is not None:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(config.settings.control_period, self._on_timer)
            self.destroy_timer(self._watchdog)
            self._watchdog = self.create_timer(config.settings.control_period,
                                               self._on_watchdog, clock=self._steady)

    def _health(self, now: float) -> list[Status]:
        sup, config = self._supervisor, self._params.config
        saturated, adapting = self._saturated, self._adapting
        self._saturated = self._adapting = 0
        odom = frame = math.inf
        reason, estimates, mode = "not configured", {}, config.controller.mode.value
        if sup is not None:
            reason = sup.unsafe_reason
            odom = math.inf if sup.odometry_stamp is None else now - sup.odometry_stamp
            frame = math.inf if sup.frame_stamp is None else now - sup.frame_stamp
            estimates = sup.controller.estimates.as_dict()
        return [controller_status(status_name(self, "control"), self._lifecycle,
                                  self._ticks.window(now), config.settings.control_period,
                                  reason, odom, frame, saturated, adapting, mode, estimates,
                                  hardware_id(self))]

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _warn(self, text: str | None) -> None:
        if text is not None:
            self.get_logger().warning(text, throttle_duration_sec=WARN_PERIOD)

    def _on_clock(self, _msg: ClockMsg) -> None:
        self._supervisor.on_clock(time.monotonic())

    def _on_odometry(self, msg: Odometry) -> None:
        twist = msg.twist.twist
        frames = self._supervisor.check_odometry_frames(msg.header.frame_id, msg.child_frame_id)
        if frames is not None:
            self.get_logger().warning(frames)
        self._warn(self._supervisor.on_odometry(_seconds(msg.header.stamp), twist.linear.x,
                                                twist.angular.z, self._now()))

    def _on_features(self, msg: PointStamped) -> None:
        p = msg.point
        self._warn(self._supervisor.on_features(_seconds(msg.header.stamp), p.x, p.y, p.z,
                                                self._now()))

    def _on_curve_features(self, msg: TwistWithCovarianceStamped) -> None:
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        self._warn(self._supervisor.on_features(_seconds(msg.header.stamp), lin.x, lin.y, ang.x,
                                                self._now(), kappa=lin.z))

    def _on_timer(self) -> None:
        """Exactly one wheel_torques per tick, whatever happens."""
        now = self.get_clock().now()
        seconds = now.nanoseconds * 1e-9
        result = self._supervisor.step(seconds, time.monotonic())
        self._ticks.tick(seconds)
        self._saturated += result.state.get("saturated", 0.0) > 0.0
        self._adapting += result.state.get("adapting", 0.0) > 0.0
        self._emit(now.to_msg(), result)

    def _on_watchdog(self) -> None:
        """Zero torque on the wall clock while the node's clock stands still."""
        result = self._supervisor.watchdog(time.monotonic())
        if result is not None:
            self._emit(self.get_clock().now().to_msg(), result)

    def _emit(self, stamp, result: StepResult) -> None:
        for notice in result.notices:
            if not notice.warning:
                self.get_logger().info(notice.text)
            elif notice.throttled:
                self._warn(notice.text)
            else:
                self.get_logger().warning(notice.text)
        self._publish(stamp, result)

    def _publish(self, stamp, result: StepResult) -> None:
        self._torque_pub.publish(Float64MultiArray(data=[float(t) for t in result.torques]))
        if result.cmd is not None:
            self._publish_cmd(stamp, result.cmd)
        state = JointState()
        state.header.stamp = stamp
        state.name = list(STATE_NAMES)
        state.position = [float(result.state.get(k, math.nan)) for k in STATE_NAMES]
        self._state_pub.publish(state)

    def _publish_cmd(self, stamp, cmd: tuple[float, float]) -> None:
        twist = TwistStamped()
        twist.header.stamp = stamp
        twist.header.frame_id = self._supervisor.settings.base_frame
        twist.twist.linear.x, twist.twist.angular.z = map(float, cmd)
        self._cmd_vel_pub.publish(twist)


def _set_priority(priority: int) -> None:
    """SCHED_FIFO for this thread and the threads started after it (rclpy's, DDS's)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as err:
        print(f"controller: --priority {priority} not applied ({err}; needs CAP_SYS_NICE): "
              "normal scheduling", file=sys.stderr, flush=True)


def main(args: list[str] | None = None) -> int:
    """
    Run ``controller [--executor single|events] --ros-args ...``.

    ``events`` selects rclpy.experimental.EventsExecutor (lower timer jitter and CPU,
    bench/bench_controller.py). ``--priority N`` (1-99) runs the process, and the DDS
    threads it starts, under SCHED_FIFO priority N: ticks on time under CPU load (needs
    CAP_SYS_NICE; docs/controller.md, "Reliability"). ``--autostart`` configures and
    activates the managed node at start-up.
    """
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog="controller", description=__doc__.splitlines()[0])
    parser.add_argument("--executor", choices=("single", "events"), default="single",
                        help="executor to spin the node in (default: SingleThreadedExecutor)")
    parser.add_argument("--autostart", action="store_true",
                        help="configure and activate at start-up (default: wait, unconfigured, "
                             "for `ros2 lifecycle set` or a launch file's transitions)")
    parser.add_argument("--priority", type=int, default=0, choices=range(0, 100),
                        metavar="N", help="SCHED_FIFO priority 1-99 (default 0: normal)")
    options = parser.parse_args(remove_ros_args(argv)[1:])
    if options.priority:
        _set_priority(options.priority)

    def spin(node: ControllerNode, stop: SignalStop) -> int:
        executor = make_executor(options.executor, node.context)
        executor.add_node(node)
        try:
            spin_until(executor, lambda: stop.requested, context=node.context, period=0.1)
        finally:
            executor.remove_node(node)
            executor.shutdown(timeout_sec=1.0)
        return 0

    return run_node(partial(ControllerNode, autostart=options.autostart), NODE_NAME, argv, spin)


if __name__ == "__main__":
    raise SystemExit(main())
