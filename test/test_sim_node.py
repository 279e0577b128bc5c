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
SimNode spun in an rclpy executor with real messages.

Rates, the lockstep protocol and determinism, bad torque input, topic names, parameters
(read-only, live changes, rejection).
"""
from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter

from _packaging_helpers import source_tree_env
from _sim_helpers import NS, FeatureEcho, TopicLog, TorqueSource
from conftest import initialised_context, make_executor, spin_until
from sim_node.node import SimNode
from sim_node.physics import DiffDrivePhysics, PhysicsParams

REPO = Path(__file__).resolve().parent.parent
PAPER_YAML = str(REPO / "config" / "paper.yaml")
MS = 1_000_000


def sim_node(context, **params) -> SimNode:
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return SimNode(context=context, parameter_overrides=overrides,
                   cli_args=["--ros-args", "--params-file", PAPER_YAML])


def smooth_torques(t: float) -> list:
    return [1.0 + 0.6 * math.sin(2.0 * t), 1.1 + 0.6 * math.cos(3.0 * t)]


def has_final_sensors(log: TopicLog, t_ns: int) -> bool:
    """Tell whether the final state (stamped t = duration) arrived on every topic due then."""
    streams = [log.pose, [o[0] for o in log.odom]]
    if t_ns % (100 * MS) == 0:
        streams += [log.image, log.info, [t for t, *_ in log.truth]]
    return all(s and s[-1] == t_ns for s in streams)


def spin_run(context, sim: SimNode, log: TopicLog | None, timeout: float) -> None:
    """Spin until the sim has finished and ``log`` has its final sensors."""
    executor = make_executor(context)
    for node in (sim, log) if log is not None else (sim,):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: sim.finished, timeout), \
            f"stuck at t = {sim.sim_time_ns / NS}"
        if log is not None:
            end = sim.sim_time_ns
            assert spin_until(executor, lambda: has_final_sensors(log, end), 10.0)
    finally:
        executor.remove_node(sim)
        if log is not None:
            executor.remove_node(log)
        executor.shutdown(timeout_sec=1.0)


def run_lockstep(context, duration: float, schedule=smooth_torques, **params):
    sim = sim_node(context, timing_mode="lockstep", duration=duration, **params)
    torque, echo = TorqueSource(schedule, context=context), FeatureEcho(context=context)
    log = TopicLog(context=context)
    executor = make_executor(context)
    for n in (sim, torque, echo, log):
        executor.add_node(n)
    try:
        assert spin_until(executor, lambda: sim.finished, 30.0), \
            f"stuck at t = {sim.sim_time_ns / NS}"
        assert spin_until(executor, lambda: has_final_sensors(log, sim.sim_time_ns)
                          and echo.images >= len(log.image), 10.0)
        return sim, torque, echo, log
    finally:
        executor.shutdown(timeout_sec=1.0)
        for n in (sim, torque, echo, log):
            n.destroy_node()


def test_lockstep_rates_stamps_and_protocol(ros_context) -> None:
    sim, torque, echo, log = run_lockstep(ros_context, 1.0)
    assert [t for t, *_ in log.odom] == [k * 20 * MS for k in range(51)]  # 50 Hz, 0 .. 1.0 s
    assert log.pose == [k * 20 * MS for k in range(51)]
    assert log.image == [k * 100 * MS for k in range(11)]  # 10 Hz
    assert log.info == log.image and [t for t, *_ in log.truth] == log.image
    # /clock = 0 while starting, then every control period up to the last one before 1.0 s.
    ticks = sorted(set(log.clock))
    assert ticks == [k * 10 * MS for k in range(100)]
    assert echo.images == 11
    # One torque per clock tick after 0 (the 100 Hz timer first fires at 0.01 s).
    assert [t for t, _ in torque.sent] == [k * 10 * MS for k in range(1, 100)]
    img = log.image_msgs[0]
    assert (img.width, img.height, img.encoding, img.step) == (640, 480, "mono8", 640)
    assert img.header.frame_id == "camera_optical_frame"
    assert len(img.data) == 640 * 480
    info = log.info_msgs[0]
    assert (info.width, info.height, info.distortion_model) == (640, 480, "plumb_bob")
    assert list(info.k) == [160.0, 0.0, 319.5, 0.0, 160.0, 239.5, 0.0, 0.0, 1.0]
    assert list(info.d) == [0.0] * 5 and info.header.frame_id == "camera_optical_frame"
    assert log.odom_covariance[0] == [0.0] * 36  # no odometry noise


@pytest.mark.slow
def test_lockstep_across_processes(ros_context) -> None:
    """Torque source and feature echo in a child process; no period may time out."""
    env = source_tree_env(REPO / "test")
    child = subprocess.Popen([sys.executable, str(REPO / "test" / "_sim_helpers.py")], env=env)
    sim = sim_node(ros_context, timing_mode="lockstep", duration=0.5, lockstep_timeout=5.0)
    log = TopicLog(context=ros_context)
    try:
        spin_run(ros_context, sim, log, 40.0)
    finally:
        child.terminate()
        child.wait(timeout=10)
        sim.destroy_node()
        log.destroy_node()
    assert sim.torque_messages == 49  # one per clock tick 0.01 .. 0.49
    assert [t for t, *_ in log.odom] == [k * 20 * MS for k in range(26)]
    assert sim.physics.state[3] > 0.1  # driven by the other process's torques


def test_lockstep_applies_each_torque_over_its_own_period(ros_context) -> None:
    """
    The odometry twist equals an offline pymunk run fed with the same torques.

    The torque published at clock t acts on [t, t + 0.01), and nothing acts at t = 0.
    """
    sim, torque, _, log = run_lockstep(ros_context, 0.6)
    offline = DiffDrivePhysics(PhysicsParams(torque_limit=20.0), 0.0, -2.0, 0.0)
    sent = dict(torque.sent)
    expected = {}
    for k in range(61):
        t_ns = k * 10 * MS
        if t_ns % (20 * MS) == 0:
            _, _, _, v, w = offline.state
            expected[t_ns] = (v, w)
        if k < 60:
            offline.set_torques(*sent.get(t_ns, [0.0, 0.0]))
            offline.step(10)
    for t_ns, v, w, *_ in log.odom:
        assert v == pytest.approx(expected[t_ns][0], abs=1e-12)
        assert w == pytest.approx(expected[t_ns][1], abs=1e-12)
    assert np.allclose(sim.physics.state, offline.state, atol=1e-12)


@pytest.mark.slow
def test_lockstep_is_deterministic_with_noise() -> None:
    """Two runs, each in its own context, with odometry and image noise on."""
    results = []
    for _ in range(2):
        with initialised_context() as context:
            _, _, _, log = run_lockstep(context, 1.0, odom_wheel_speed_noise=0.05, seed=7)
            results.append((log.odom, log.truth, log.odom_covariance[0]))
    assert len(results[0][0]) == 51
    assert results[0] == results[1]
    # The noise is really there: v jitters although the torques are smooth.
    v = np.array([o[1] for o in results[0][0]])
    assert np.std(np.diff(v, 2)) > 1e-3
    covariance = results[0][2]  # var(v) = (r sigma)^2 / 2, var(w) = (r sigma)^2 / (2 l^2)
    assert covariance[0] == pytest.approx((0.25 * 0.05) ** 2 / 2.0)
    assert covariance[35] == pytest.approx((0.25 * 0.05) ** 2 / (2.0 * 0.5 ** 2))


@pytest.mark.slow
def test_bad_torques_are_rejected_and_a_silent_stream_times_out(ros_context) -> None:
    def schedule(t: float):
        if t <= 0.1 + 1e-9:
            return [1.0, 2.0]
        if t <= 0.15 + 1e-9:
            return [5.0]  # wrong length
        if t <= 0.2 + 1e-9:
            return [float("nan"), 1.0]
        if t <= 0.25 + 1e-9:
            return [float("inf"), 1.0]
        return None  # silence: lockstep times out each period, the motors go to zero

    sim = sim_node(ros_context, timing_mode="lockstep", duration=0.4, lockstep_timeout=0.1,
                   torque_timeout=0.2, lockstep_wait_for_features=False)
    applied: dict[int, tuple[float, float]] = {}
    original = sim.physics.set_torques

    def spy(tau_l: float, tau_r: float):
        applied[sim.sim_time_ns] = original(tau_l, tau_r)
        return applied[sim.sim_time_ns]

    sim.physics.set_torques = spy
    nodes = [sim, TorqueSource(schedule, context=ros_context)]
    executor = make_executor(ros_context)
    for n in nodes:
        executor.add_node(n)
    try:
        assert spin_until(executor, lambda: sim.finished, 30.0)
    finally:
        executor.shutdown(timeout_sec=1.0)
        for n in nodes:
            n.destroy_node()
    assert applied[0] == (0.0, 0.0)
    assert applied[50 * MS] == (1.0, 2.0)
    assert applied[120 * MS] == (1.0, 2.0)  # wrong length: last valid torque held
    assert applied[170 * MS] == (1.0, 2.0)  # NaN: held
    assert applied[240 * MS] == (1.0, 2.0)  # inf: held
    assert applied[300 * MS] == (1.0, 2.0)  # 0.2 s after the last valid one (0.1 s): still held
    assert applied[310 * MS] == (0.0, 0.0)  # > torque_timeout: zero torque
    assert applied[390 * MS] == (0.0, 0.0)
    assert sim.rejected_torque_messages == 15


def test_realtime_mode_publishes_in_sim_time(ros_context) -> None:
    sim = sim_node(ros_context, timing_mode="realtime", rate_factor=4.0, duration=0.5)
    log = TopicLog(context=ros_context)
    try:
        start = time.monotonic()
        spin_run(ros_context, sim, log, 20.0)
        wall = time.monotonic() - start
    finally:
        sim.destroy_node()
        log.destroy_node()
    assert [t for t, *_ in log.odom] == [k * 20 * MS for k in range(26)]
    assert log.image == [k * 100 * MS for k in range(6)]
    assert sorted(set(log.clock)) == [k * 10 * MS for k in range(50)]
    assert wall > 0.5 / 4.0 * 0.8  # paced by the wall clock, not free-running
    assert sim.physics.state[3] == 0.0  # no torque publisher: at rest


def test_topic_names_are_relative_but_clock(ros_context) -> None:
    sim = SimNode(context=ros_context, namespace="/robot1")
    try:
        published = {name for name, _ in sim.get_publisher_names_and_types_by_node(
            "sim_node", "/robot1")}
        subscribed = {name for name, _ in sim.get_subscriber_names_and_types_by_node(
            "sim_node", "/robot1")}
    finally:
        sim.destroy_node()
    assert {"/robot1/odom", "/robot1/camera/image_raw", "/robot1/camera/camera_info",
            "/robot1/sim/ground_truth/pose", "/robot1/sim/ground_truth/line_features",
            "/clock"} <= published
    assert "/robot1/wheel_torques" in subscribed


def test_live_parameters_change_a_realtime_run(ros_context) -> None:
    """rate_factor, duration and the odometry noise change a run in progress."""
    sim = sim_node(ros_context, timing_mode="realtime", rate_factor=0.5, duration=100.0)
    log = TopicLog(context=ros_context)
    executor = make_executor(ros_context)
    executor.add_node(sim)
    executor.add_node(log)
    try:
        assert spin_until(executor, lambda: len(log.odom) >= 2, 10.0)
        changes = [Parameter("rate_factor", value=50.0), Parameter("duration", value=1.0),
                   Parameter("odom_wheel_speed_noise", value=0.1)]
        assert all(r.successful for r in sim.set_parameters(changes))
        start = time.monotonic()
        assert spin_until(executor, lambda: sim.finished, 10.0)
        wall = time.monotonic() - start
        assert spin_until(executor, lambda: has_final_sensors(log, 1000 * MS), 10.0)
    finally:
        executor.shutdown(timeout_sec=1.0)
        sim.destroy_node()
        log.destroy_node()
    assert sim.sim_time_ns == 1000 * MS
    assert wall < 0.9 / 0.5  # far faster than at rate_factor 0.5 (1.8 s of wall time)
    assert log.odom_covariance[0] == [0.0] * 36
    assert log.odom_covariance[-1][0] == pytest.approx((0.25 * 0.1) ** 2 / 2.0)


def test_parameters_are_validated(ros_context) -> None:
    sim = sim_node(ros_context)
    try:
        ok = sim.set_parameters([Parameter("torque_limit", value=5.0)])[0]
        assert ok.successful and sim.physics.params.torque_limit == 5.0
        assert sim.set_parameters([Parameter("lockstep_timeout", value=0.3)])[0].successful
        for name, value, words in [("mass", 5.0, "read-only"), ("torque_limit", -1.0, "range"),
                                   ("rate_factor", 0.0, "range"), ("duration", float("nan"), ""),
                                   ("lockstep_wait_for_features", "yes", "type"),
                                   ("timing_mode", "lockstep", "read-only"),
                                   ("physics_dt", 0.002, "read-only"),
                                   ("use_sim_time", True, "use_sim_time")]:
            result = sim.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful, name
            assert result.reason and words.lower() in result.reason.lower(), (name, result.reason)
        assert sim.get_parameter("mass").value == 10.0
        assert sim.physics.params.torque_limit == 5.0
    finally:
        sim.destroy_node()


@pytest.mark.parametrize("params, message", [
    ({"odom_period": 0.015}, "multiple of control_period"),
    ({"physics_dt": 0.003}, "divide control_period"),
    ({"timing_mode": "fast"}, "timing_mode"),
    ({"encoding": "yuv"}, "encoding"),
    ({"use_sim_time": True}, "use_sim_time"),
    ({"tape_color_rgb": [1.0, 2.0]}, "tape_color_rgb"),
    ({"distortion": [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}, "distortion: must have 0 or 4"),
])
def test_bad_start_up_parameters_raise_with_a_reason(ros_context, params, message) -> None:
    with pytest.raises(ValueError, match=message):
        sim_node(ros_context, **params)


def test_out_of_range_start_up_parameter_is_a_clear_error(ros_context) -> None:
    with pytest.raises(rclpy.exceptions.InvalidParameterValueException, match="mass"):
        sim_node(ros_context, mass=-1.0)


def run_main(*ros_args: str) -> subprocess.CompletedProcess:
    env = source_tree_env()
    return subprocess.run([sys.executable, "-c",
                           "import sys; from sim_node.node import main; sys.exit(main())",
                           "--ros-args", *ros_args],
                          env=env, capture_output=True, text=True, timeout=30)


@pytest.mark.slow
def test_main_exits_with_an_error_on_bad_parameters() -> None:
    proc = run_main("-p", "odom_period:=0.015")
    assert proc.returncode == 1
    assert "multiple of control_period" in proc.stderr + proc.stdout


@pytest.mark.slow
def test_main_exits_after_the_run_duration() -> None:
    proc = run_main("--params-file", PAPER_YAML, "-p", "duration:=0.3", "-p", "rate_factor:=5.0")
    assert proc.returncode == 0, proc.stderr
    assert "sim finished at t = 0.300 s" in proc.stderr + proc.stdout
