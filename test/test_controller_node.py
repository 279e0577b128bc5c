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
ControllerNode with scripted inputs: outputs, safety states, bad input, parameters.

Real nodes in one SingleThreadedExecutor, real messages; the test driver owns /clock
(lockstep: one /clock tick -> exactly one /wheel_torques).
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from _controller_helpers import TICK_NS, Driver, controller_rig, settle, tick, wait_for
from visionpf_ros.bringup.params import load_parameter_file, node_parameters
from visionpf_ros.core.control.controller import STATE_FIELDS
from visionpf_ros.core.control.supervisor import PARAMETERS, STATE_NAMES
from visionpf_ros.nodes.controller import WARN_PERIOD

PAPER_YAML = Path(__file__).resolve().parent.parent / "config" / "paper.yaml"
S = 1_000_000_000  # ns per s


@pytest.fixture
def rig(ros_module_context):
    """(executor, driver, make) where make(**overrides) adds a sim-time ControllerNode."""
    yield from controller_rig(ros_module_context)


def feed(driver: Driver, ns: int, *, v: float = 0.3, w: float = 0.0, rho: float = 0.2,
         theta: float = 0.1, odom: bool = True, frame: bool = True) -> None:
    if odom:
        driver.publish_odom(ns, v, w)
    if frame:
        driver.publish_features(ns, rho, theta)


def run_ticks(executor, driver, node, first: int, last: int, **feed_kw) -> None:
    """Ticks first..last (in control periods) with odometry every 2 and frames every 10."""
    for k in range(first, last + 1):
        ns = k * TICK_NS
        feed(driver, ns, odom=k % 2 == 0, frame=k % 10 == 0, **feed_kw)
        settle(executor, 0.0)
        tick(executor, driver, node, ns)


def test_zero_torque_until_data_then_control_one_message_per_tick(rig) -> None:
    executor, driver, make = rig
    node = make()
    for k in range(1, 6):  # no data at all
        assert tick(executor, driver, node, k * TICK_NS) == (0.0, 0.0)
    s = driver.states[-1]
    assert s["active"] == 0.0 and s["stale_odometry"] == 1.0 and s["stale_features"] == 1.0
    run_ticks(executor, driver, node, 10, 40)
    settle(executor, 0.1)
    assert len(driver.torques) == len(driver.states) == 5 + 31  # exactly one per tick
    s = driver.states[-1]
    assert s["active"] == 1.0 and s["line_lost"] == 0.0
    assert driver.torques[-1] != (0.0, 0.0)
    assert all(math.isfinite(x) for tau in driver.torques for x in tau)
    # same labels on every message, STATE_FIELDS first
    assert set(driver.state_names) == {STATE_NAMES}
    assert STATE_NAMES[:len(STATE_FIELDS)] == STATE_FIELDS
    # the frame in use is the one stamped 0.4 s, predicted forward with the odometry
    assert s["frame_stamp"] == pytest.approx(0.4)
    assert s["frame_age"] == pytest.approx(0.0)
    assert s["tau_left"] == driver.torques[-1][0] and s["tau_right"] == driver.torques[-1][1]


def test_prediction_between_frames_uses_odometry(rig) -> None:
    executor, driver, make = rig
    node = make(mode="dynamic", gamma=1.0)
    run_ticks(executor, driver, node, 10, 19, v=1.0, w=0.5, rho=0.2, theta=0.1)
    s = driver.states[-1]
    # frame at 0.1 s, now 0.19 s: theta = 0.1 - w dt, rho follows gamma v sin(theta)
    dt = 0.09
    assert s["theta"] == pytest.approx(0.1 - 0.5 * dt, abs=1e-9)
    expected_rho = 0.2 + (math.cos(0.1 - 0.5 * dt) - math.cos(0.1)) / 0.5
    assert s["rho"] == pytest.approx(expected_rho, abs=1e-9)


@pytest.mark.slow
def test_line_lost_brakes_with_frozen_estimates_and_resumes(rig, capfd) -> None:
    """
    An explicit "no line" freezes the adaptation at once.

    The law runs on the prediction until the last valid frame (0.3 s) is feature_timeout
    (0.5 s) old, then the controlled stop (the odometry is fresh).
    """
    executor, driver, make = rig
    node = make(feature_timeout=0.5)
    run_ticks(executor, driver, node, 10, 30)
    assert driver.states[-1]["active"] == 1.0
    frozen = None
    for k in range(31, 91):
        ns = k * TICK_NS
        if k % 2 == 0:
            driver.publish_odom(ns, 0.3, 0.0)
        if k % 10 == 0:
            driver.publish_features(ns, math.nan, math.nan, 0.0)  # the explicit "no line"
        settle(executor, 0.0)
        tick(executor, driver, node, ns)
        if k == 41:
            frozen = node.supervisor.controller.estimates
        if k == 60:  # within the timeout: still steering on the prediction, not adapting
            s = driver.states[-1]
            assert s["line_lost"] == 1.0 and s["active"] == 1.0 and s["adapting"] == 0.0
            assert driver.torques[-1] != (0.0, 0.0)
            assert node.supervisor.controller.estimates == frozen
    s = driver.states[-1]
    assert driver.torques[-1][0] < 0.0 and driver.torques[-1][1] < 0.0  # braking from 0.3 m/s
    assert s["braking"] == 1.0 and s["v_d_dot"] == -1.0 and s["v_d"] < 0.3
    assert s["line_lost"] == 1.0 and s["active"] == 0.0 and s["adapting"] == 0.0
    assert node.supervisor.controller.estimates == frozen
    # no-line frames never anchor
    assert node.supervisor.predictor.anchor.stamp == pytest.approx(0.3)
    run_ticks(executor, driver, node, 91, 110)
    assert driver.states[-1]["active"] == 1.0 and driver.states[-1]["line_lost"] == 0.0
    settle(executor, 0.05)
    err = capfd.readouterr().err
    assert err.count("braking to rest") == 1  # one line on entering
    assert err.count("controlling") == 2           # at start-up and on leaving


def test_low_confidence_counts_as_no_line(rig) -> None:
    executor, driver, make = rig
    node = make(confidence_threshold=0.6)
    run_ticks(executor, driver, node, 10, 29)
    driver.publish_odom(30 * TICK_NS, 0.3, 0.0)
    driver.publish_features(30 * TICK_NS, 0.2, 0.1, 0.3)
    wait_for(executor, lambda: node.supervisor.frame_stamp == pytest.approx(0.3))
    before = node.supervisor.controller.estimates
    tick(executor, driver, node, 30 * TICK_NS)
    s = driver.states[-1]
    assert s["line_lost"] == 1.0 and s["adapting"] == 0.0
    assert node.supervisor.controller.estimates == before
    # the low-confidence frame was not used
    assert node.supervisor.predictor.anchor.stamp == pytest.approx(0.2)


@pytest.mark.slow
def test_stale_odometry_and_stale_features_stop_and_recover(rig) -> None:
    executor, driver, make = rig
    node = make(odometry_timeout=0.1, feature_timeout=0.5)
    run_ticks(executor, driver, node, 10, 20)
    # odometry stops, frames go on
    for k in range(21, 40):
        if k % 10 == 0:
            driver.publish_features(k * TICK_NS, 0.2, 0.1)
        settle(executor, 0.0)
        tick(executor, driver, node, k * TICK_NS)
    s = driver.states[-1]
    assert driver.torques[-1] == (0.0, 0.0) and s["stale_odometry"] == 1.0
    assert s["stale_features"] == 0.0 and s["odometry_age"] == pytest.approx(0.19)
    run_ticks(executor, driver, node, 40, 45)
    assert driver.states[-1]["active"] == 1.0
    # frames stop, odometry goes on: control continues on the prediction up to the timeout
    for k in range(46, 120):
        if k % 2 == 0:
            driver.publish_odom(k * TICK_NS, 0.3, 0.0)
        settle(executor, 0.0)
        tick(executor, driver, node, k * TICK_NS)
        s = driver.states[-1]
        assert s["active"] == float(k * 0.01 - 0.4 <= 0.5 + 1e-9), k
    assert s["stale_features"] == 1.0 and s["braking"] == 1.0
    assert driver.torques[-1][0] < 0.0 and driver.torques[-1][1] < 0.0
    run_ticks(executor, driver, node, 120, 125)
    assert driver.states[-1]["active"] == 1.0


def test_non_finite_input_is_ignored(rig) -> None:
    executor, driver, make = rig
    node = make()
    run_ticks(executor, driver, node, 10, 20)
    last_odom = node.supervisor.odometry_stamp
    driver.publish_odom(22 * TICK_NS, math.nan, 0.0)
    driver.publish_odom(22 * TICK_NS, 0.1, math.inf)
    driver.publish_features(22 * TICK_NS, math.inf, 0.1, 1.0)  # confident but non-finite
    driver.publish_features(22 * TICK_NS, 0.1, math.nan, 0.9)
    settle(executor, 0.1)
    assert node.supervisor.odometry_stamp == last_odom
    assert node.supervisor.predictor.anchor.stamp == pytest.approx(0.2)
    tau = tick(executor, driver, node, 21 * TICK_NS)
    assert all(math.isfinite(x) for x in tau) and driver.states[-1]["active"] == 1.0


def test_each_kind_of_bad_input_has_its_own_warning_throttle(rig, capfd) -> None:
    """Issue 31: one throttle for all warnings let one kind hide another."""
    executor, driver, make = rig
    node = make()
    run_ticks(executor, driver, node, 10, 20)
    capfd.readouterr()
    start = time.monotonic()
    driver.publish_odom(22 * TICK_NS, math.nan, 0.0)  # warns, and starts the odometry throttle
    settle(executor, 0.05)
    for _ in range(10):  # within that throttle period: the features still warn, once
        driver.publish_features(22 * TICK_NS, 0.1, math.nan, 0.9)
        settle(executor, 0.01)
    settle(executor, 0.1)
    elapsed = time.monotonic() - start
    err = capfd.readouterr().err
    odometry = err.count("non-finite twist")
    features = err.count("but non-finite")
    assert odometry == 1 and features >= 1, err
    assert features <= 1 + elapsed / WARN_PERIOD, err  # throttled, not one line per frame


def test_backwards_and_future_stamps_are_ignored(rig) -> None:
    executor, driver, make = rig
    node = make(future_stamp_tolerance=0.05)
    run_ticks(executor, driver, node, 10, 30)
    anchor = node.supervisor.predictor.anchor
    driver.publish_features(25 * TICK_NS, 0.9, 0.5)   # older than the last frame (0.3 s)
    driver.publish_odom(10 * TICK_NS, 5.0, 5.0)       # older than the last odometry
    driver.publish_features(40 * TICK_NS, 0.9, 0.5)   # 0.1 s ahead of now = 0.3 s
    driver.publish_odom(40 * TICK_NS, 5.0, 5.0)
    settle(executor, 0.1)
    assert node.supervisor.predictor.anchor == anchor
    sup = node.supervisor
    assert sup.odometry_stamp == pytest.approx(0.3) and sup.twist == (0.3, 0.0)
    # within the tolerance is accepted (lockstep publishes sensors just before the clock)
    driver.publish_features(33 * TICK_NS, 0.25, 0.1)
    assert wait_for(executor, lambda: sup.predictor.anchor.stamp == pytest.approx(0.33))


def test_time_jumping_backwards_resets_the_buffers(rig) -> None:
    executor, driver, make = rig
    node = make()
    run_ticks(executor, driver, node, 10, 30)
    driver.publish_clock(2 * TICK_NS)  # simulator restarted; rcl re-arms the timer
    settle(executor, 0.05)
    assert tick(executor, driver, node, 3 * TICK_NS) == (0.0, 0.0)
    assert node.supervisor.predictor.anchor is None and node.supervisor.odometry_stamp is None
    run_ticks(executor, driver, node, 10, 15)
    assert driver.states[-1]["active"] == 1.0


def test_message_burst_gives_one_finite_torque_per_tick(rig) -> None:
    executor, driver, make = rig
    node = make()
    run_ticks(executor, driver, node, 10, 12)
    for j in range(200):  # a burst of stale-to-current messages, in order
        ns = 12 * TICK_NS + j * 50_000
        driver.publish_odom(ns, 0.3 + 1e-3 * j, 0.01 * j)
        if j % 20 == 0:
            driver.publish_features(ns, 0.2, 0.1)
    n = len(driver.torques)
    for k in range(13, 33):
        tick(executor, driver, node, k * TICK_NS)
    settle(executor, 0.1)
    assert len(driver.torques) == n + 20
    assert all(math.isfinite(x) for tau in driver.torques for x in tau)


def test_value_error_in_the_core_gives_zero_torque_not_an_exception(rig) -> None:
    executor, driver, make = rig
    node = make()
    run_ticks(executor, driver, node, 10, 20)
    driver.publish_odom(21 * TICK_NS, 1e200, 0.0)  # finite, but the law overflows
    settle(executor, 0.05)
    assert tick(executor, driver, node, 21 * TICK_NS) == (0.0, 0.0)
    assert driver.states[-1]["bad_value"] == 1.0
    run_ticks(executor, driver, node, 22, 25)
    assert driver.states[-1]["bad_value"] == 0.0 and driver.states[-1]["active"] == 1.0


def test_kinematic_mode_publishes_cmd_vel_zero_when_unsafe(rig) -> None:
    executor, driver, make = rig
    node = make(mode="kinematic", v_d=0.7)
    tick(executor, driver, node, 1 * TICK_NS)
    run_ticks(executor, driver, node, 10, 20)
    settle(executor, 0.05)
    assert driver.cmd_vel[0] == (0.0, 0.0)
    v, w = driver.cmd_vel[-1]
    assert v == 0.7 and w == pytest.approx(driver.states[-1]["w_cmd"]) and w != 0.0


def test_ramp_profile_feeds_v_d_and_its_derivative(rig) -> None:
    executor, driver, make = rig
    node = make(profile="ramp", accel_limit=0.5, v_d=2.0)
    run_ticks(executor, driver, node, 10, 30, v=0.0)
    s = driver.states[-1]
    assert s["v_d"] == pytest.approx(0.5 * 0.2) and s["v_d_dot"] == 0.5
    # a new profile set at run time restarts from the measured speed
    run_ticks(executor, driver, node, 31, 35, v=0.3)
    assert node.set_parameters([Parameter("accel_limit", value=1.0)])[0].successful
    run_ticks(executor, driver, node, 36, 36, v=0.3)
    s = driver.states[-1]
    assert s["v_d"] == 0.3 and s["v_d_dot"] == 1.0


def test_parameters_validated_and_applied_at_run_time(rig) -> None:
    executor, driver, make = rig
    node = make()
    bad = node.set_parameters([Parameter("estimate_min_ratio", value=1.0)])[0]
    assert not bad.successful and "min_ratio < 1 < max_ratio" in bad.reason
    bad = node.set_parameters([Parameter("mode", value="pid")])[0]
    assert not bad.successful and "mode: must be one of" in bad.reason
    bad = node.set_parameters([Parameter("theta_a", value=3.0)])[0]  # out of the declared range
    assert not bad.successful
    bad = node.set_parameters([Parameter("profile", value="sine")])[0]
    assert not bad.successful and "profile" in bad.reason
    assert node.get_parameter("mode").value == "adaptive"
    ok = node.set_parameters_atomically([Parameter("k_theta", value=2.0),
                                         Parameter("mode", value="dynamic"),
                                         Parameter("torque_limit", value=5.0)])
    assert ok.successful
    cfg = node.supervisor.controller.config
    assert cfg.gains.k_theta == 2.0 and cfg.mode.value == "dynamic" and cfg.torque_limit == 5.0
    # a new period recreates the timer: one torque per 0.02 s, none in between
    assert node.set_parameters([Parameter("control_period", value=0.02)])[0].successful
    assert node.supervisor.settings.control_period == 0.02
    for k in range(1, 6):
        tick(executor, driver, node, k * 2 * TICK_NS)
    n = len(driver.torques)
    driver.publish_clock(11 * TICK_NS)
    settle(executor, 0.1)
    assert len(driver.torques) == n


def test_paper_yaml_loads(rig) -> None:
    """
    The node started with --params-file config/paper.yaml runs that file's configuration.

    The one the core builds from the file's controller section.
    """
    executor, driver, make = rig
    section = node_parameters(load_parameter_file(PAPER_YAML), "controller", declared=PARAMETERS)
    # sim_params() overrides clock_timeout for tests that own /clock: give the file's value
    node = make(cli_args=["--ros-args", "--params-file", str(PAPER_YAML)],
                clock_timeout=section["clock_timeout"])
    expected = PARAMETERS.build({k: v for k, v in section.items() if k in PARAMETERS})
    assert node.supervisor.config == expected
    assert expected != PARAMETERS.build()  # the file changes something (the nominal model)
    assert {name: node.get_parameter(name).value for name in section} == section


def test_saturated_torques_freeze_adaptation(rig) -> None:
    executor, driver, make = rig
    node = make(torque_limit=0.01)
    run_ticks(executor, driver, node, 10, 20, rho=1.0, theta=0.7)
    s = driver.states[-1]
    assert s["active"] == 1.0 and s["saturated"] == 1.0 and s["adapting"] == 0.0
    assert max(abs(x) for x in driver.torques[-1]) == pytest.approx(0.01)
    controller = node.supervisor.controller
    assert controller.estimates == controller.config.initial_estimates
