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

The world (physics, camera, odometry, torque hold) is ``sim_node.simulation``, one period's
steps ``sim_node.host``, the lockstep protocol ``sim_node.lockstep``, its start gates
``sim_node.start_gate``, the messages and publishers ``sim_node.messages``, the parameters
``sim_node.config`` (docs/simulator.md). Topics and protocol: docs/interfaces.md.
"""
from __future__ import annotations

from typing import Any, Callable, Optional

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray

from visionpf_ros import topics
from visionpf_ros.core.monitoring.health import LockstepHealth, Status
from visionpf_ros.nodes.diagnostics import NodeDiagnostics, Warnings, hardware_id, status_name
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.nodes.runner import run_node, spin_until_done

from .config import PARAMETERS, SimConfig, seconds_to_ns
from .fleet import fleet_robots, simulated_robots, startup_text, subscribe_each
from .host import SimHost
from .lockstep import Lockstep
from .physics import DiffDrivePhysics
from .start_gate import START_GATE_TIMEOUT_S, StartGate

FINAL_DRAIN_S = 0.5  # [s] wall time main() keeps spinning after the run finished
STARTUP_POLL_S = 0.05  # [s] wall period of /clock = 0 and the peer check before lockstep starts
WARN_PERIOD = 2.0  # [s] per warning kind


class SimNode(Node):
    """
    The simulator node.

    ``finished`` turns True once ``duration`` sim seconds have elapsed. In lockstep its
    :class:`sim_node.host.SimHost` is the :class:`sim_node.lockstep.LockstepHost`.
    """

    def __init__(self, node_name: str = "sim_node", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        if self.get_parameter("use_sim_time").value:
            raise ValueError("sim_node owns /clock: use_sim_time must be false for it")
        self.add_on_set_parameters_callback(self._keep_own_clock)
        self._params = NodeParameters(self, PARAMETERS, self._on_change)
        cfg: SimConfig = self._params.config
        self.torque_messages = 0
        self.rejected_torque_messages = 0

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # one robot (topics in the node's namespace), or a world's fleet (one namespace each)
        self._sim, self._gate, self._out, names = simulated_robots(self, cfg, reliable)
        robots = names != ("",)
        self._out.messages.set_twist_variance(*self._sim.odometry.twist_variance)
        self._subs_torque = subscribe_each(self, names, Float64MultiArray, topics.WHEEL_TORQUES,
                                           self._on_torque, reliable)
        self._warnings = Warnings(self, WARN_PERIOD)
        # health: O(1) counters per period, read by a 1 Hz wall-clock diagnostics timer
        self._host = SimHost(self._sim, self._out, LockstepHealth(self._sim.t_ns),
                             self._warnings.warn, self.get_logger().info)
        self.finished_future = Future()  # done when finished (runner.spin_until's wake)
        self._host.on_finished.append(lambda: self.finished_future.set_result(True))
        self._diagnostics = NodeDiagnostics(self, self._status, single_publisher=None if robots
                                            else topics.WHEEL_TORQUES)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        timing = cfg.timing
        self._lockstep: Optional[Lockstep] = None
        self._start_gates: list[StartGate] = []
        self._realtime_timer = None
        if timing.mode == "lockstep":
            self._lockstep = Lockstep(self._host, timing.lockstep_timeout,
                                      timing.wait_for_features)
            self._host.lockstep = self._lockstep
            self._lockstep.timer = self.create_timer(timing.lockstep_timeout,
                                                     self._lockstep.timer_fired, clock=steady,
                                                     autostart=False)
            self._subs_features = subscribe_each(self, names, PointStamped, topics.LINE_FEATURES,
                                                 self._on_features, reliable)
            self._startup_timer = self.create_timer(STARTUP_POLL_S, self._on_startup_tick,
                                                    clock=steady)
        else:
            self._realtime_timer = self.create_timer(timing.realtime_period,
                                                     self._host.realtime_tick, clock=steady)
            self._host.on_finished.append(self._realtime_timer.cancel)
        self.get_logger().info(startup_text(self._params.values, cfg, fleet_robots(cfg)))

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

    def hold_start_until(self, ready: Callable[[], bool], timeout: float = START_GATE_TIMEOUT_S,
                         what: str = "start gate") -> None:
        """Lockstep: start only once ``ready()`` too (``sim_node.start_gate``; asked in turn)."""
        self._start_gates.append(StartGate(ready, timeout, what))

    def _keep_own_clock(self, params: list[Parameter]) -> SetParametersResult:
        if any(p.name == "use_sim_time" and p.value for p in params):
            return SetParametersResult(successful=False,
                                       reason="sim_node owns /clock: use_sim_time must stay false")
        return SetParametersResult(successful=True)

    def _on_change(self, cfg: SimConfig, _changed: frozenset[str]) -> None:
        self._sim.reconfigure(cfg)
        self._out.messages.set_twist_variance(*self._sim.odometry.twist_variance)
        if self._realtime_timer is not None:
            self._realtime_timer.timer_period_ns = seconds_to_ns(cfg.timing.realtime_period)
        if self._lockstep is not None:
            self._lockstep.wait_for_features = cfg.timing.wait_for_features
            self._lockstep.timeout = cfg.timing.lockstep_timeout
            self._lockstep.timer.timer_period_ns = seconds_to_ns(cfg.timing.lockstep_timeout)

    def _on_torque(self, fields: tuple, name: str = "") -> None:  # cdr_fields' (data,)
        self.torque_messages += 1
        if not (self._sim.command(name, fields[0]) if name else self._sim.command(fields[0])):
            self.rejected_torque_messages += 1
            self._warnings.warn("torque", f"{self._subs_torque[name].topic_name} rejected (need "
                                f"2 finite values [tau_left, tau_right], got {list(fields[0])}); "
                                "holding the last valid torque")
        if self._lockstep is not None and (self._gate is None or self._gate.torque(name)):
            self._lockstep.torques_arrived()

    def _on_features(self, fields: tuple, name: str = "") -> None:  # (stamp_ns, x, y, z)
        t = fields[0]
        if self._gate is None or self._gate.features(name, t):
            self._lockstep.features_arrived(t)

    def _on_startup_tick(self) -> None:
        if self._startup_timer is None:
            return  # the EventsExecutor can still fire a timer just destroyed (under load)
        self._host.publish_clock()  # sim time 0, for late joiners
        visible = self._heard(self._subs_torque) and self._out.subscribers(topics.CLOCK) > 0
        if self._lockstep.wait_for_features:
            visible = (visible and self._heard(self._subs_features)
                       and self._out.subscribers(topics.IMAGE) > 0)
        if not self._lockstep.peers_visible(visible):
            return
        for gate in self._start_gates:  # a gate is asked once those before it have opened
            may_start, warning = gate.open()
            self._warnings.warn("start gate", warning)
            if not may_start:
                return
        self.destroy_timer(self._startup_timer)
        self._startup_timer = None
        self.get_logger().info("lockstep: peers found, starting")
        self._lockstep.start()

    def _heard(self, subscriptions: dict) -> bool:
        return all(self.count_publishers(sub.topic_name) > 0 for sub in subscriptions.values())

    def _status(self, _now: float) -> list[Status]:
        return [self._host.health.status(
            status_name(self, "simulation"), self._sim.config.timing.mode, self._sim.t_ns,
            self._sim.finished, hardware_id(self))]


def main(args: Optional[list[str]] = None) -> int:
    """
    ``ros2 run visionpf_ros sim_node``; 0 once a run of finite ``duration`` is finished.

    So a launch file can end the system on the simulator's exit; the final messages get
    ``FINAL_DRAIN_S`` to reach late subscribers.
    """
    return run_node(SimNode, "sim_node", args,
                    spin_until_done(lambda node: node.finished, FINAL_DRAIN_S))


if __name__ == "__main__":
    raise SystemExit(main())
