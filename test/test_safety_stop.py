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
Issue 14, item 4: a robot that loses the line brakes to rest instead of coasting.

"Zero torque" on a lost line let the robot roll on (4.97 m in a 10 s detector outage). The
closed loop here is the real simulator (pymunk physics, lockstep) and the real controller
(config/paper.yaml: adaptive, every estimate 50 % off); a relay stands in for the detector
with the simulator's true features and then goes silent. The stopping distance is measured
from the tick the stop starts (feature_timeout after the last frame) to rest, with the
robot on the line at 0.5 and at 2 m/s. ``stop_mode: zero_torque`` shows the old coasting.

Printed (``-s``): the figures quoted in docs/controller.md, "Reliability".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pytest
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.parameter import Parameter

from _polling import poll
from conftest import make_executor
from visionpf_ros.core.control import supervisor as sup_module

PAPER_YAML = Path(__file__).resolve().parent.parent / "config" / "paper.yaml"
OUTAGE_AT = 1.0  # [s] sim: the detector goes silent
REST = 0.005     # [m/s]


class Relay(Node):
    """A perfect detector: the simulator's true features, while ``enabled``."""

    def __init__(self, context) -> None:
        super().__init__("stop_relay", context=context)
        self.enabled = True
        self.pub = self.create_publisher(PointStamped, "/line_features", 10)
        self.create_subscription(PointStamped, "/sim/ground_truth/line_features",
                                 self._on_truth, 10)

    def _on_truth(self, msg: PointStamped) -> None:
        if self.enabled:
            self.pub.publish(msg)


@dataclass
class Stop:
    v0: float                 # speed when the stop began [m/s]
    distance: float           # from the stop's start to rest (or to the end) [m]
    time_to_rest: float       # [s] (inf: never)
    peak_decel: float         # largest deceleration over a 20 ms odometry interval [m/s^2]
    drift: float              # movement over the last second at rest [m]
    since_outage: float       # distance from the outage to rest [m]


def run_outage(ros_context, v0: float, stop_mode: str = "brake", after: float = 3.0) -> Stop:
    from sim_node.node import SimNode
    from visionpf_ros.nodes.controller import ControllerNode

    cli = ["--ros-args", "--params-file", str(PAPER_YAML)]
    duration = OUTAGE_AT + 0.5 + v0 / 1.0 + after
    executor = make_executor(ros_context)
    relay = Relay(ros_context)
    controller = ControllerNode(
        context=ros_context, cli_args=cli, autostart=True, parameter_overrides=[
            Parameter("v_d", value=v0), Parameter("stop_mode", value=stop_mode)])
    sim = SimNode(context=ros_context, cli_args=cli, parameter_overrides=[
        Parameter(k, value=v) for k, v in dict(
            timing_mode="lockstep", duration=duration, lockstep_wait_for_features=False,
            start_x=0.0, start_y=0.0, start_yaw=math.pi / 4, start_speed=v0).items()])
    nodes = [relay, controller, sim]
    samples: list[tuple[float, float, float, float]] = []  # (t, x, y, v)
    stop_at = None
    try:
        for node in nodes:
            executor.add_node(node)

        def step() -> None:  # one executor turn, then a sample of the simulated robot
            nonlocal stop_at
            executor.spin_once(timeout_sec=0.05)
            t = sim.sim_time_ns * 1e-9
            if not samples or t > samples[-1][0]:
                x, y, _, v, _ = sim.physics.state
                samples.append((t, x, y, v))
            if t >= OUTAGE_AT:
                relay.enabled = False
            if stop_at is None and controller.supervisor.mode in ("brake", "zero") \
                    and t > OUTAGE_AT:
                stop_at = len(samples) - 1
        poll(lambda: sim.finished, 60.0, spin=step, period=0.0)
        assert sim.finished, f"sim reached only {sim.sim_time_ns * 1e-9:.2f} s"
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()
    assert stop_at is not None, "the controller never stopped controlling"
    t0, x0, y0, vs = samples[stop_at]
    assert t0 == pytest.approx(OUTAGE_AT + 0.5, abs=0.11)  # feature_timeout after the last frame
    rest = next((i for i in range(stop_at, len(samples)) if abs(samples[i][3]) < REST), None)
    last = rest if rest is not None else len(samples) - 1
    _, xr, yr, _ = samples[last]
    outage = next(i for i, s in enumerate(samples) if s[0] >= OUTAGE_AT)
    decel = [-(b[3] - a[3]) / (b[0] - a[0]) for a, b in zip(samples[stop_at::2],
                                                            samples[stop_at + 2::2])]
    tail = [s for s in samples if s[0] >= samples[-1][0] - 1.0]
    return Stop(vs, math.hypot(xr - x0, yr - y0),
                samples[rest][0] - t0 if rest is not None else math.inf, max(decel),
                math.hypot(tail[-1][1] - tail[0][1], tail[-1][2] - tail[0][2]),
                math.hypot(xr - samples[outage][1], yr - samples[outage][2]))


@pytest.mark.slow
@pytest.mark.parametrize("v0", [0.5, 2.0])
def test_lost_line_brakes_to_rest_with_bounded_deceleration(ros_context, v0) -> None:
    decel = sup_module.SupervisorSettings().stop_decel
    stop = run_outage(ros_context, v0)
    print(f"\nbrake from {stop.v0:.2f} m/s: {stop.distance:.3f} m in {stop.time_to_rest:.2f} s "
          f"(ramp alone {v0 ** 2 / (2 * decel):.3f} m), peak decel {stop.peak_decel:.2f} m/s^2, "
          f"from the outage {stop.since_outage:.3f} m, drift at rest {stop.drift * 1e3:.2f} mm/s")
    assert stop.v0 == pytest.approx(v0, rel=0.05)
    assert stop.time_to_rest < v0 / decel + 2.5
    # 50 % off in mass the ramp is followed late: bounded by a third more than the ramp
    assert stop.distance < 1.35 * v0 ** 2 / (2 * decel) + 0.15
    assert stop.peak_decel <= 1.1 * decel
    assert stop.drift < 0.005  # held at rest


@pytest.mark.slow
def test_zero_torque_stop_mode_coasts_as_before(ros_context) -> None:
    """The fault: with zero torque the robot keeps its speed (no rolling friction)."""
    stop = run_outage(ros_context, 0.5, stop_mode="zero_torque", after=2.0)
    print(f"\nzero torque from {stop.v0:.2f} m/s: {stop.distance:.3f} m in the "
          f"{0.5 + 2.0:.1f} s observed, still moving")
    assert stop.time_to_rest == math.inf
    assert stop.distance > 0.9 * 0.5 * 2.4


def stopped_supervisor(rho: float, **values) -> tuple[sup_module.ControllerSupervisor, float]:
    """Build a supervisor whose last frame (rho, at 0.1 s) timed out; odometry keeps coming."""
    sup = sup_module.ControllerSupervisor(sup_module.PARAMETERS.build(values))
    assert sup.on_odometry(0.1, 0.4, 0.0, 0.1) is None
    assert sup.on_features(0.1, rho, 0.0, 1.0, 0.1) is None
    assert sup.step(0.11).state["active"] == 1.0
    now = 0.11
    while sup.mode == "control":
        now += 0.01
        assert sup.on_odometry(now, 0.4, 0.0, now) is None
        sup.step(now)
    return sup, now


@pytest.mark.parametrize("rho, sign", [(0.3, 1.0), (-0.3, -1.0)])
def test_search_turns_towards_the_side_the_line_was_seen_for_one_turn(rho, sign) -> None:
    sup, t0 = stopped_supervisor(rho, search_turn_rate=1.0)
    assert sup.mode == "brake"
    r = sup.step(t0 + 0.01)
    assert r.state["searching"] == 1.0 and r.state["w_cmd"] == sign * 1.0
    assert sign * r.state["u_dif"] > 0.0  # turning towards the line's side (rho > 0: left)
    assert sup.on_odometry(t0 + 2 * math.pi + 0.1, 0.0, 0.0, t0 + 2 * math.pi + 0.1) is None
    r = sup.step(t0 + 2 * math.pi + 0.1)  # one full turn later
    assert r.state["searching"] == 0.0 and r.state["w_cmd"] == 0.0


def test_search_is_off_by_default_and_zero_torque_on_request() -> None:
    sup, t0 = stopped_supervisor(0.3)
    r = sup.step(t0 + 0.01)
    assert r.state["searching"] == 0.0 and r.state["w_cmd"] == 0.0 and r.state["braking"] == 1.0
    sup, t0 = stopped_supervisor(0.3, stop_mode="zero_torque")
    r = sup.step(t0 + 0.01)
    assert sup.mode == "zero" and r.torques == (0.0, 0.0) and r.state["braking"] == 0.0


def test_kinematic_modes_command_the_ramp_to_rest() -> None:
    sup, t0 = stopped_supervisor(0.3, mode="kinematic", stop_decel=2.0)
    stop_start = t0
    r = sup.step(t0 + 0.1)
    v, w = r.cmd
    assert v == pytest.approx(0.4 - 2.0 * (t0 + 0.1 - stop_start), abs=1e-9) and w == 0.0


@pytest.mark.parametrize("v0", [0.5, 2.0])
def test_with_an_exact_model_the_stop_follows_the_ramp(v0) -> None:
    """Core and reference plant, model exact: v0^2 / (2 stop_decel), deceleration <= stop_decel."""
    import numpy as np

    from visionpf_ros.core.control.plant import ReferencePlant
    from visionpf_ros.core.control.robot import RobotParams

    sup = sup_module.ControllerSupervisor(sup_module.PARAMETERS.build(
        {"mode": "dynamic", "v_d": v0}))  # nominal = the true robot (10 kg, 1 kg m^2)
    plant = ReferencePlant(RobotParams())
    state = np.array([0.0, 0.0, 0.0, v0, 0.0])
    assert sup.on_features(0.0, 0.0, 0.0, 1.0, 0.0) is None  # one frame, then nothing
    decel, start = [], None
    for k in range(1, 700):
        now = k * 0.01
        assert sup.on_odometry(now, state[3], state[4], now) is None
        r = sup.step(now)
        if start is None and r.state["braking"] == 1.0:
            start = state.copy()
        v_before = state[3]
        state = plant.step(state, *r.torques, 0.01)
        if start is not None:
            decel.append((v_before - state[3]) / 0.01)
    assert start is not None and abs(state[3]) < 1e-3
    distance = math.hypot(state[0] - start[0], state[1] - start[1])
    print(f"\nexact model from {v0} m/s: {distance:.3f} m, peak decel {max(decel):.3f} m/s^2")
    assert distance == pytest.approx(v0 ** 2 / 2.0, rel=0.03, abs=0.01)
    assert max(decel) <= 1.0 + 1e-6
