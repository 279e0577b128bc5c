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
Test helpers for the controller node: a scripted driver and a test-only plant loop.

The driver owns /clock (lockstep) and publishes odometry / line features; the plant loop
drives the core's ReferencePlant and publishes /odom and the true features (optionally
late, noisy).

Both run in the same executor as the real ControllerNode and talk to it with real
messages; one ``tick`` = sensors due at t, /clock = t, wait for the one /wheel_torques.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from _polling import poll, spin_for
from visionpf_ros.core.geometry.camera import CameraMount, GroundLine, line_features
from visionpf_ros.core.control.plant import ReferencePlant
from visionpf_ros.core.control.robot import RobotParams

PAPER_LINE = GroundLine.from_slope_intercept(1.0, 0.0)
TICK_NS = 10_000_000  # T_control


def time_msg(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def sim_params(**overrides) -> list[Parameter]:
    """
    parameter_overrides for a ControllerNode on sim time.

    The tests own /clock and may pause it (discovery on a loaded machine): the clock
    watchdog waits 30 s unless a test sets ``clock_timeout``.
    """
    values = {"use_sim_time": True, "clock_timeout": 30.0, **overrides}
    return [Parameter(k, value=v) for k, v in values.items()]


def state_dict(msg: JointState) -> dict[str, float]:
    return dict(zip(msg.name, msg.position))


class Driver(Node):
    """Owns /clock; publishes scripted /odom and /line_features; records the outputs."""

    def __init__(self, context, name: str = "controller_test_driver") -> None:
        super().__init__(name, context=context)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.odom_pub = self.create_publisher(Odometry, "/odom", 10)
        self.feat_pub = self.create_publisher(PointStamped, "/line_features", 10)
        self.torques: list[tuple[float, float]] = []
        self.states: list[dict[str, float]] = []
        self.state_names: list[tuple[str, ...]] = []
        self.cmd_vel: list[tuple[float, float]] = []
        self.torque_sub = self.create_subscription(
            Float64MultiArray, "/wheel_torques", lambda m: self.torques.append(tuple(m.data)), 100)
        self.state_sub = self.create_subscription(JointState, "/controller/state",
                                                  self._on_state, 100)
        self.create_subscription(TwistStamped, "/cmd_vel", lambda m: self.cmd_vel.append(
            (m.twist.linear.x, m.twist.angular.z)), 100)

    def _on_state(self, msg: JointState) -> None:
        self.state_names.append(tuple(msg.name))
        self.states.append(state_dict(msg))

    def publish_odom(self, stamp_ns: int, v: float, w: float, pose=(0.0, 0.0, 0.0)) -> None:
        msg = Odometry()
        msg.header.stamp = time_msg(stamp_ns)
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose[0]), float(pose[1])
        msg.pose.pose.orientation.z = math.sin(pose[2] / 2)
        msg.pose.pose.orientation.w = math.cos(pose[2] / 2)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(v), float(w)
        self.odom_pub.publish(msg)

    def publish_features(self, stamp_ns: int, rho: float, theta: float,
                         confidence: float = 1.0) -> None:
        msg = PointStamped()
        msg.header.stamp = time_msg(stamp_ns)
        msg.header.frame_id = "camera_optical_frame"
        msg.point.x, msg.point.y, msg.point.z = float(rho), float(theta), float(confidence)
        self.feat_pub.publish(msg)

    def publish_clock(self, ns: int) -> None:
        self.clock_pub.publish(Clock(clock=time_msg(ns)))


def wait_for(executor, predicate, timeout: float = 2.0) -> bool:
    """Spin ``executor`` until ``predicate()`` (True) or ``timeout`` wall seconds (False)."""
    return poll(predicate, timeout, spin=executor, period=0.005)


def connect(executor, driver: Driver, controller, timeout: float = 5.0) -> None:
    """Wait until the DDS graph has matched both ways."""
    ok = wait_for(executor, lambda: (driver.clock_pub.get_subscription_count() >= 1
                                     and driver.odom_pub.get_subscription_count() >= 1
                                     and driver.feat_pub.get_subscription_count() >= 1
                                     and driver.torque_sub.get_publisher_count() >= 1
                                     and driver.state_sub.get_publisher_count() >= 1),
                  timeout)
    assert ok, "controller and test driver did not discover each other"


def controller_rig(context, driver_name: str = "controller_test_driver"):
    """
    Yield (executor, driver, make).

    make(cli_args=None, **overrides) adds a sim-time ControllerNode connected to the driver;
    every node is destroyed afterwards.
    """
    from conftest import make_executor
    from visionpf_ros.nodes.controller import ControllerNode

    executor = make_executor(context)
    driver = Driver(context, name=driver_name)
    executor.add_node(driver)
    made = []

    def make(cli_args=None, **overrides):
        node = ControllerNode(context=context, parameter_overrides=sim_params(**overrides),
                              cli_args=cli_args, autostart=True)  # a managed node, active
        executor.add_node(node)
        connect(executor, driver, node)
        made.append(node)
        return node

    try:
        yield executor, driver, make
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in made + [driver]:
            node.destroy_node()


def tick(executor, driver: Driver, controller, ns: int,
         timeout: float = 2.0) -> tuple[float, float]:
    """Publish /clock = ns and wait for the controller's torque (and state) of that tick."""
    n_tau, n_state = len(driver.torques), len(driver.states)
    driver.publish_clock(ns)
    ok = wait_for(executor, lambda: len(driver.torques) > n_tau and len(driver.states) > n_state,
                  timeout)
    assert ok, f"no /wheel_torques for the tick at {ns * 1e-9:.2f} s"
    return driver.torques[-1]


def settle(executor, seconds: float = 0.05) -> None:
    """Spin ``executor`` for ``seconds``: only to see that nothing more arrives."""
    spin_for(executor, seconds)


@dataclass
class PlantRun:
    """Samples of a closed-loop run with the reference plant (1 row per tick)."""

    t: list[float] = field(default_factory=list)
    true_rho: list[float] = field(default_factory=list)       # physical camera
    true_theta: list[float] = field(default_factory=list)
    centred_rho: list[float] = field(default_factory=list)    # virtual centred camera
    centred_theta: list[float] = field(default_factory=list)
    states: list[dict[str, float]] = field(default_factory=list)
    torques: list[tuple[float, float]] = field(default_factory=list)


class PlantLoop:
    """
    The controller closed around ReferencePlant, in lockstep over real messages.

    Images every ``image_period_ticks`` (10 -> 0.1 s), odometry every ``odom_period_ticks``
    (2 -> 0.02 s); the features of the image captured at t are published ``latency_ticks``
    later with stamp t (a slow detector), with Gaussian noise ``noise`` on rho and theta.
    """

    def __init__(self, executor, driver: Driver, controller, *, robot: RobotParams = RobotParams(),
                 mount: CameraMount = CameraMount(), line: GroundLine = PAPER_LINE,
                 start=(0.0, -2.0, 0.0), image_period_ticks: int = 10,
                 odom_period_ticks: int = 2, latency_ticks: int = 0, noise: float = 0.0,
                 seed: int = 0) -> None:
        self.executor, self.driver, self.controller = executor, driver, controller
        self.plant = ReferencePlant(robot)
        self.mount, self.line = mount, line
        self.state = np.array([*start, 0.0, 0.0])
        self.image_period, self.odom_period = image_period_ticks, odom_period_ticks
        self.latency = latency_ticks
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        # (publish tick, stamp ns, rho, theta)
        self.pending: list[tuple[int, int, float, float]] = []
        self.k = 0
        self.tau = (0.0, 0.0)

    def run(self, seconds: float) -> PlantRun:
        out = PlantRun()
        for _ in range(int(round(seconds / (TICK_NS * 1e-9)))):
            self.step(out)
        return out

    def step(self, out: PlantRun | None = None) -> None:
        k, ns = self.k, self.k * TICK_NS
        x, y, yaw, v, w = self.state
        if k % self.odom_period == 0:
            self.driver.publish_odom(ns, v, w, (x, y, yaw))
        if k % self.image_period == 0:
            rho, theta = line_features(x, y, yaw, self.line, self.mount)
            if self.noise:
                rho += self.noise * self.rng.standard_normal()
                theta += self.noise * self.rng.standard_normal()
            self.pending.append((k + self.latency, ns, rho, theta))
        due = [p for p in self.pending if p[0] <= k]
        self.pending = [p for p in self.pending if p[0] > k]
        for _, stamp, rho, theta in due:
            self.driver.publish_features(stamp, rho, theta)
        if due:  # like lockstep_wait_for_features: the frame is in before the clock moves
            supervisor = self.controller.supervisor
            wait_for(self.executor, lambda: supervisor.frame_stamp is not None
                     and supervisor.frame_stamp >= due[-1][1] * 1e-9 - 1e-12)
        if k > 0:  # a 100 Hz timer created at t = 0 first fires at 0.01 s
            self.tau = tick(self.executor, self.driver, self.controller, ns)
            if out is not None:
                rho_t, theta_t = line_features(x, y, yaw, self.line, self.mount)
                centred = CameraMount(self.mount.height)
                rho_0, theta_0 = line_features(x, y, yaw, self.line, centred)
                out.t.append(ns * 1e-9)
                out.true_rho.append(rho_t)
                out.true_theta.append(theta_t)
                out.centred_rho.append(rho_0)
                out.centred_theta.append(theta_0)
                out.states.append(self.driver.states[-1])
                out.torques.append(self.tau)
        else:
            self.driver.publish_clock(0)
        self.state = self.plant.step(self.state, *self.tau, TICK_NS * 1e-9)
        self.k += 1
