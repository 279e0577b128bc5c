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

A thin shell over the ROS-free ``ControllerSupervisor`` (core/control/supervisor.py). It
converts messages (``nodes.messages``; ``cdr_messages``: tape_path in, the 100 Hz outputs out,
as bytes), declares the parameters (``supervisor.PARAMETERS``) and, while active, publishes
one ``wheel_torques`` per tick (the lockstep simulator waits for it), ``cmd_vel``, ``~/state``;
a steady timer zero torque while the clock stands still. Health: ``/diagnostics``. Docs:
controller.md, ros_interfaces.md.
"""
from __future__ import annotations

import time
from functools import partial
from typing import Any

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState, Range
from std_msgs.msg import Float64MultiArray

from visionpf_ros import topics
from visionpf_ros.core.control.supervisor import (PARAMETERS, STATE_NAMES, ControllerSupervisor,
                                                  StepResult, SupervisorConfig)
from visionpf_ros.core.monitoring.health import ControllerHealth, Status
from visionpf_ros.nodes import cdr_messages, messages, realtime
from visionpf_ros.nodes.diagnostics import NodeDiagnostics, Warnings, hardware_id, status_name
from visionpf_ros.nodes.lifecycle import ManagedNode
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.recording.cdr_fields import OdometryFields

NODE_NAME = "controller"
STATE_TOPIC = "~/state"  # private: /controller/state under the default name, follows a rename
WARN_PERIOD = 2.0  # [s] throttle of repeated warnings
SUCCESS = TransitionCallbackReturn.SUCCESS
_STATE = cdr_messages.StateCdr(STATE_NAMES)  # messages.state_msg's message, serialized


class ControllerNode(ManagedNode):
    """
    A managed (lifecycle) node: torques only while active (docs/ros_interfaces.md, 4).

    configure: the supervisor, the subscriptions; activate: the publishers (the lockstep
    simulator starts once ``wheel_torques`` has one) and the timers; deactivate: the timers
    stop, one zero torque (and cmd_vel); cleanup: all goes. ``autostart``: configure, activate.
    """

    def __init__(self, autostart: bool = False, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("node_name", NODE_NAME)
        super().__init__(**node_kwargs)
        self._params = NodeParameters(self, PARAMETERS, self._on_change)  # bad: ValueError
        self._supervisor: ControllerSupervisor | None = None
        self._subs: list[Any] = []  # while configured
        self._torque_pub = self._cmd_vel_pub = self._state_pub = None
        self._control: realtime.ControlTimers | None = None  # while active
        self._warnings = Warnings(self, WARN_PERIOD)
        self._health = ControllerHealth()  # O(1) per tick, read by the 1 Hz diagnostics timer
        self._diagnostics = NodeDiagnostics(self, self._status,
                                            single_publisher=topics.WHEEL_TORQUES)
        if autostart:
            self.start()

    @property
    def supervisor(self) -> ControllerSupervisor:
        """Return the core behind the node (read-only, for tests and benchmarks; configured)."""
        if self._supervisor is None:
            raise RuntimeError("the controller is not configured")
        return self._supervisor

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        config: SupervisorConfig = self._params.config
        self._supervisor = ControllerSupervisor(config)
        kind, topic, read = messages.FEATURE_INPUTS[config.settings.feature_input]
        self._subs = [self.create_subscription(kind, topic, partial(self._on_features, read), 10),
                      messages.subscribe_fields(self, Odometry, topics.ODOM, self._on_odometry),
                      self.create_subscription(Range, topics.TAPE_END, self._on_tape_end, 10),
                      cdr_messages.subscribe_tape_path(self, topics.TAPE_PATH, self._on_tape_path)]
        law, profile = config.controller, config.profile
        self.get_logger().info(
            f"controller configured: mode {law.mode.value}, v_d {profile.v_d} m/s "
            f"({profile.kind.value}), T_control {config.settings.control_period} s, nominal "
            f"m {law.robot.mass} kg, I {law.robot.inertia} kg m^2, gamma {law.gamma} 1/m")
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._torque_pub is None:
            self._torque_pub = self.create_publisher(Float64MultiArray, topics.WHEEL_TORQUES, 10)
            self._cmd_vel_pub = self.create_publisher(TwistStamped, topics.CMD_VEL, 10)
            self._state_pub = self.create_publisher(JointState, STATE_TOPIC, 10)
        self.supervisor.release_tape_end()  # an activation is the operator's new start
        self._control = realtime.ControlTimers(self, self.supervisor.settings.control_period,
                                               self._on_timer, self._on_watchdog,
                                               lambda: self._supervisor.on_clock(time.monotonic()))
        self.get_logger().info("controller active: publishing torques")
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop()
        self.get_logger().info("controller inactive: zero torque published, timer stopped")
        return SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.destroy_entities(*self._subs, self._torque_pub, self._cmd_vel_pub, self._state_pub)
        self._subs = []
        self._torque_pub = self._cmd_vel_pub = self._state_pub = self._supervisor = None
        return SUCCESS

    def _stop(self) -> None:
        """Stop the timers; a zero torque (and cmd_vel) if they were running."""
        if self._control is None:
            return
        self._control.destroy()
        self._control = None
        self._torque_pub.publish(messages.torques_msg((0.0, 0.0)))
        if self._supervisor is not None and self._supervisor.is_kinematic:
            self._cmd_vel_pub.publish(messages.cmd_vel_msg(
                self.get_clock().now().to_msg(), self._supervisor.settings.base_frame, (0, 0)))

    def _on_change(self, config: SupervisorConfig, _changed: frozenset[str]) -> None:
        if self._supervisor is None:
            return  # applied at the next configure
        period = self._supervisor.settings.control_period
        if self._supervisor.reconfigure(config):
            self.get_logger().info(f"controller reconfigured: mode {config.controller.mode.value}")
        if config.settings.control_period != period and self._control is not None:
            self._control.restart(config.settings.control_period)

    def _status(self, now: float) -> list[Status]:
        return [self._health.status(status_name(self, "control"), now, self.lifecycle_state,
                                    self._params.config, self._supervisor, hardware_id(self))]

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odometry(self, odom: OdometryFields) -> None:  # read from its CDR bytes
        self._warnings.warn("frames", self._supervisor.check_odometry_frames(  # once
            odom.frame_id, odom.child_frame_id))
        self._warnings.warn("odometry", self._supervisor.on_odometry(messages.seconds_of_ns(
            odom.stamp_ns), odom.vx, odom.wz, self._now()))

    def _on_features(self, read: Any, msg: Any) -> None:
        f = read(msg)  # Features
        self._warnings.warn("features", self._supervisor.on_features(
            messages.stamp_seconds(msg.header.stamp), f.rho, f.theta, f.confidence, self._now(),
            kappa=f.kappa))

    def _on_tape_end(self, msg: Range) -> None:
        self._warnings.warn("tape_end", self._supervisor.on_tape_end(
            messages.stamp_seconds(msg.header.stamp), *messages.tape_end_of(msg), self._now()))

    def _on_tape_path(self, sec: int, nanosec: int, poses: Any) -> None:  # from its bytes
        self._warnings.warn("tape_path", self._supervisor.on_tape_path(sec + 1e-9 * nanosec,
                                                                       poses, self._now()))

    def _on_timer(self) -> None:
        """Exactly one wheel_torques per tick, whatever happens."""
        now = self.get_clock().now()
        seconds = now.nanoseconds * 1e-9
        result = self._supervisor.step(seconds, time.monotonic())
        self._health.tick(seconds, result.state)
        self._emit(now.to_msg(), result)

    def _on_watchdog(self) -> None:
        """Zero torque on the wall clock while the node's clock stands still."""
        result = self._supervisor.watchdog(time.monotonic())
        if result is not None:
            self._emit(self.get_clock().now().to_msg(), result)

    def _emit(self, stamp: Any, result: StepResult) -> None:
        self._warnings.notices("control", result.notices)
        self._torque_pub.publish(cdr_messages.torques_cdr(*result.torques))  # serialized
        if result.cmd is not None:
            self._cmd_vel_pub.publish(messages.cmd_vel_msg(
                stamp, self._supervisor.settings.base_frame, result.cmd))
        self._state_pub.publish(_STATE.serialize(stamp.sec, stamp.nanosec, result.state))


def main(args: list[str] | None = None) -> int:
    """Run ``controller [--executor single|events] [--priority N] [--autostart] --ros-args``."""
    return realtime.main(ControllerNode, NODE_NAME, "Controller node: wheel torques at 100 Hz "
                         "from line features and odometry.", args, managed=True)


if __name__ == "__main__":
    raise SystemExit(main())
