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
ROS 2 shell of the simulator: messages, parameters, timers and wiring.

The world (physics, camera, odometry, torque hold) is ``sim_node.simulation``, the lockstep
protocol ``sim_node.lockstep`` and the parameters ``sim_node.config``. Topics and the
protocol are those of docs/interfaces.md; docs/simulator.md describes the parameters.
"""
from __future__ import annotations

import time
from typing import Any, Callable, Optional

from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64MultiArray

from visionpf_ros import topics
from visionpf_ros.core.monitoring.health import Status, simulator_status
from visionpf_ros.nodes.diagnostics import NodeDiagnostics, hardware_id, status_name
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.nodes.runner import SignalStop, make_executor, run_node, spin_until

from .config import NS_PER_S, PARAMETERS, SimConfig, seconds_to_ns
from .lockstep import Lockstep, Phase
from .messages import SensorMessages, stamp, stamp_ns
from .physics import DiffDrivePhysics
from .simulation import Simulation

FINAL_DRAIN_S = 0.5  # [s] wall time main() keeps spinning after the run finished
STARTUP_POLL_S = 0.05  # [s] wall period of /clock = 0 and the peer check before lockstep starts
START_GATE_TIMEOUT_S = 10.0  # [s] wall time a start gate may hold a visible lockstep run
PUBLISHED = ((Odometry, topics.ODOM), (PoseStamped, topics.GROUND_TRUTH_POSE),
             (PointStamped, topics.GROUND_TRUTH_FEATURES),
             (PointStamped, topics.GROUND_TRUTH_PATH_ERROR), (Image, topics.IMAGE),
             (CameraInfo, topics.CAMERA_INFO), (ClockMsg, topics.CLOCK))


class SimNode(Node):
    """
    The simulator node.

    ``finished`` turns True once ``duration`` sim seconds have elapsed. In lockstep the
    node is the :class:`sim_node.lockstep.LockstepHost`.
    """

    def __init__(self, node_name: str = "sim_node", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        if self.get_parameter("use_sim_time").value:
            raise ValueError("sim_node owns /clock: use_sim_time must be false for it")
        self.add_on_set_parameters_callback(self._keep_own_clock)
        self._params = NodeParameters(self, PARAMETERS, self._on_change)
        cfg: SimConfig = self._params.config
        self._sim = Simulation(cfg)
        self.torque_messages = 0
        self.rejected_torque_messages = 0

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # A reliable, volatile publisher matches every subscriber but a transient-local one,
        # so the publishers go without QoS-event handlers: each is one more entity in every
        # executor wait, which lockstep pays several times per control period.
        no_events = PublisherEventCallbacks(use_default_callbacks=False)
        self._pub = {topic: self.create_publisher(msg_type, topic, reliable,
                                                  event_callbacks=no_events)
                     for msg_type, topic in PUBLISHED}
        self._sub_torque = self.create_subscription(Float64MultiArray, topics.WHEEL_TORQUES,
                                                    self._on_torque, reliable)
        self._msgs = SensorMessages(cfg.intrinsics, cfg.encoding)
        self._msgs.set_twist_variance(*self._sim.odometry.twist_variance)

        # health: O(1) counters per period, read by a 1 Hz wall-clock diagnostics timer
        self._waits = {Phase.FEATURES: 0, Phase.TORQUE: 0}
        self._timeouts = 0
        self._wait_wall = 0.0
        self._wait_started: Optional[float] = None
        self._window = (time.monotonic(), self._sim.t_ns)
        self._diagnostics = NodeDiagnostics(self, self._health)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        timing = cfg.timing
        self._lockstep: Optional[Lockstep] = None
        self._start_gate: Optional[tuple[Callable[[], bool], float, str]] = None
        self._start_gate_since: Optional[float] = None
        self._realtime_timer = None
        if timing.mode == "lockstep":
            self._lockstep = Lockstep(self, timing.lockstep_timeout, timing.wait_for_features)
            self._lockstep.timer = self.create_timer(timing.lockstep_timeout,
                                                     self._lockstep.timer_fired, clock=steady,
                                                     autostart=False)
            self._sub_features = self.create_subscription(
                PointStamped, topics.LINE_FEATURES, self._on_features, reliable)
            self._startup_timer = self.create_timer(STARTUP_POLL_S, self._on_startup_tick,
                                                    clock=steady)
        else:
            self._realtime_timer = self.create_timer(timing.realtime_period,
                                                     self._on_realtime_tick, clock=steady)
        path = ("line y = {line_a} x + {line_b} (direction {line_direction})"
                if cfg.path is None else
                f"path {{path_type}} of {cfg.path.length:.2f} m "
                f"({'closed' if cfg.path.closed else 'open'})")
        text = ("sim_node: {timing_mode} mode, start ({start_x}, {start_y}) yaw {start_yaw}, "
                + path + ", camera {image_width}x{image_height} {encoding} at h = "
                "{camera_height} m")
        self.get_logger().info(text.format(**self._params.values))

    # ---- public state ---------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """Tell whether ``duration`` sim seconds have been simulated."""
        return self._sim.finished

    @property
    def sim_time_ns(self) -> int:
        return self._sim.t_ns

    @property
    def physics(self) -> DiffDrivePhysics:
        return self._sim.physics

    # ---- parameters -------------------------------------------------------------------
    def _keep_own_clock(self, params: list[Parameter]) -> SetParametersResult:
        if any(p.name == "use_sim_time" and p.value for p in params):
            return SetParametersResult(successful=False,
                                       reason="sim_node owns /clock: use_sim_time must stay false")
        return SetParametersResult(successful=True)

    def _on_change(self, cfg: SimConfig, _changed: frozenset[str]) -> None:
        self._sim.reconfigure(cfg)
        self._msgs.set_twist_variance(*self._sim.odometry.twist_variance)
        if self._realtime_timer is not None:
            self._realtime_timer.timer_period_ns = seconds_to_ns(cfg.timing.realtime_period)
        if self._lockstep is not None:
            self._lockstep.wait_for_features = cfg.timing.wait_for_features
            self._lockstep.timeout = cfg.timing.lockstep_timeout
            self._lockstep.timer.timer_period_ns = seconds_to_ns(cfg.timing.lockstep_timeout)

    # ---- inputs -------------------------------------------------------------------------
    def _on_torque(self, msg: Float64MultiArray) -> None:
        self.torque_messages += 1
        if not self._sim.command(msg.data):
            self.rejected_torque_messages += 1
            self.get_logger().warning(
                f"{self._sub_torque.topic_name} rejected (need 2 finite values [tau_left, "
                f"tau_right], got {list(msg.data)}); holding the last valid torque",
                throttle_duration_sec=2.0)
        if self._lockstep is not None:
            self._lockstep.torques_arrived()

    def _on_features(self, msg: PointStamped) -> None:
        self._lockstep.features_arrived(stamp_ns(msg.header.stamp))

    # ---- timers -------------------------------------------------------------------------
    def _on_startup_tick(self) -> None:
        if self._startup_timer is None:
            return  # the EventsExecutor can still fire a timer just destroyed (under load)
        self.publish_clock()  # sim time 0, for late joiners
        visible = (self.count_publishers(self._sub_torque.topic_name) > 0
                   and self._pub[topics.CLOCK].get_subscription_count() > 0)
        if self._lockstep.wait_for_features:
            visible = (visible and self.count_publishers(self._sub_features.topic_name) > 0
                       and self._pub[topics.IMAGE].get_subscription_count() > 0)
        if self._lockstep.peers_visible(visible) and self._start_gate_open():
            self.destroy_timer(self._startup_timer)
            self._startup_timer = None
            self.get_logger().info("lockstep: peers found, starting")
            self._lockstep.start()

    def hold_start_until(self, ready: Callable[[], bool], timeout: float = START_GATE_TIMEOUT_S,
                         what: str = "start gate") -> None:
        """
        Lockstep: start only once ``ready()`` too (e.g. a recorder matched every publisher).

        After ``timeout`` wall seconds of peers being visible the run starts anyway, with one
        warning naming ``what``: a gate never holds a run forever.
        """
        self._start_gate = (ready, timeout, what)
        self._start_gate_since = None

    def _start_gate_open(self) -> bool:
        if self._start_gate is None:
            return True
        ready, timeout, what = self._start_gate
        if ready():
            return True
        now = time.monotonic()
        if self._start_gate_since is None:
            self._start_gate_since = now
        if now - self._start_gate_since < timeout:
            return False
        self.get_logger().warning(f"lockstep: {what} not ready after {timeout} s: starting anyway")
        return True

    def _on_realtime_tick(self) -> None:
        """One control period paced by the wall clock: torques arriving later act next period."""
        if not self.finish_if_due():
            self.publish_sensors()
            self.publish_clock()
            self.integrate()

    # ---- LockstepHost -------------------------------------------------------------------
    def _health(self, _now: float) -> list[Status]:
        wall, t_ns = time.monotonic(), self._sim.t_ns
        (wall0, t0_ns), self._window = self._window, (wall, t_ns)
        feature_waits, torque_waits = self._waits[Phase.FEATURES], self._waits[Phase.TORQUE]
        timeouts, wait_wall = self._timeouts, self._wait_wall
        self._waits = {Phase.FEATURES: 0, Phase.TORQUE: 0}
        self._timeouts, self._wait_wall = 0, 0.0
        return [simulator_status(
            status_name(self, "simulation"), self._sim.config.timing.mode, t_ns / NS_PER_S,
            (t_ns - t0_ns) / NS_PER_S, wall - wall0, feature_waits, torque_waits, timeouts,
            wait_wall, self._sim.finished, hardware_id(self))]

    def _wait_begins(self, phase: Phase) -> None:
        if self._lockstep is not None:
            self._waits[phase] += 1
            self._wait_started = time.monotonic()

    def _wait_ends(self) -> None:
        if self._wait_started is not None:
            self._wait_wall += time.monotonic() - self._wait_started
            self._wait_started = None

    def timed_out(self, phase: Phase) -> None:
        self._timeouts += 1
        t, timeout = self.sim_time_ns / NS_PER_S, self._lockstep.timeout
        if phase is Phase.FEATURES:
            self.get_logger().warning(f"lockstep: no /line_features stamped {t:.3f} s within "
                                      f"{timeout} s; going on", throttle_duration_sec=2.0)
        else:
            self.get_logger().warning(f"lockstep: no /wheel_torques after /clock {t:.3f} s within "
                                      f"{timeout} s; holding the last torque",
                                      throttle_duration_sec=2.0)

    def finish_if_due(self) -> bool:
        if self._sim.reached_end():
            if self._realtime_timer is not None:
                self._realtime_timer.cancel()
            self.publish_sensors()  # the final state, stamped t = duration
            x, y, yaw, v, w = self._sim.physics.state
            self.get_logger().info(f"sim finished at t = {self.sim_time_ns / NS_PER_S:.3f} s: "
                                   f"pose ({x:.3f}, {y:.3f}, {yaw:.3f}), v = {v:.3f} m/s, "
                                   f"w = {w:.3f} rad/s")
        return self._sim.finished

    def integrate(self) -> None:
        self._wait_ends()
        if self._sim.step():
            self.get_logger().warning(
                f"no valid /wheel_torques for {self._sim.config.timing.torque_timeout} s (sim "
                "time): motors at zero torque", throttle_duration_sec=2.0)

    def publish_clock(self) -> None:
        self._wait_ends()
        self._pub[topics.CLOCK].publish(self._msgs.clock(self.sim_time_ns))
        if self._lockstep is not None and self._lockstep.phase is not Phase.STARTUP \
                and self.sim_time_ns > 0:
            self._wait_begins(Phase.TORQUE)

    def publish_sensors(self) -> bool:
        """Publish what is due at the sim time; True if an image was published."""
        s = self._sim.sensors()
        t = stamp(s.t_ns)
        if s.odometry is not None:
            self._pub[topics.ODOM].publish(self._msgs.fill_odometry(t, s.odometry))
            self._pub[topics.GROUND_TRUTH_POSE].publish(self._msgs.fill_pose(t, s.pose))
            self._pub[topics.GROUND_TRUTH_PATH_ERROR].publish(
                self._msgs.fill_path_error(t, s.path_error))
        if s.image is None:
            return False
        truth, info, image = self._msgs.fill_camera(t, s.image.tobytes(), s.features)
        self._pub[topics.GROUND_TRUTH_FEATURES].publish(truth)
        self._pub[topics.CAMERA_INFO].publish(info)
        self._pub[topics.IMAGE].publish(image)
        if self._lockstep is not None and self._lockstep.wait_for_features:
            self._wait_begins(Phase.FEATURES)
        return True


def spin_until_finished(node: SimNode, stop: SignalStop) -> None:
    """
    Spin until shut down or, with ``duration`` > 0, until the run is finished.

    Then a little longer, so that the final messages reach late subscribers.
    """
    executor = make_executor("single", node.context)
    executor.add_node(node)
    try:
        spin_until(executor, lambda: node.finished or stop.requested, context=node.context)
        if not stop.requested:
            spin_until(executor, lambda: stop.requested, FINAL_DRAIN_S, context=node.context)
    finally:
        executor.shutdown(timeout_sec=1.0)


def main(args: Optional[list[str]] = None) -> int:
    """
    ``ros2 run visionpf_ros sim_node``; 0 once a run of finite ``duration`` is finished.

    So a launch file can end the system on the simulator's exit.
    """
    return run_node(SimNode, "sim_node", args, spin_until_finished)


if __name__ == "__main__":
    raise SystemExit(main())
