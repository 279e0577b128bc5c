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
ControllerSupervisor without DDS: every safety and input rule of the controller node.

test_controller_node.py runs the same rules through the real node over DDS.

Time is in control periods k (now = k T); odometry every 2 periods and frames every 10,
as in the node tests.
"""
from __future__ import annotations

import math
from dataclasses import replace

import pytest

from visionpf_ros.core.control.controller import STATE_FIELDS
from visionpf_ros.core.control.supervisor import (PARAMETERS, STATE_NAMES, ControllerSupervisor,
                                                  StepResult, SupervisorConfig, SupervisorSettings)

T = 0.01  # [s] the default control_period


def make(**values) -> ControllerSupervisor:
    return ControllerSupervisor(PARAMETERS.build(values))


def run(sup: ControllerSupervisor, first: int, last: int, *, v: float = 0.3, w: float = 0.0,
        rho: float = 0.2, theta: float = 0.1, odom: bool = True, frames: bool = True,
        confidence: float = 1.0) -> list[StepResult]:
    """Periods first..last: odometry every 2, frames every 10, then one step each."""
    results = []
    for k in range(first, last + 1):
        now = k * T
        if odom and k % 2 == 0:
            assert sup.on_odometry(now, v, w, now) is None
        if frames and k % 10 == 0:
            assert sup.on_features(now, rho, theta, confidence, now) is None
        results.append(sup.step(now))
    return results


def texts(results: list[StepResult]) -> list[str]:
    return [n.text for r in results for n in r.notices]


def test_zero_torque_until_data_then_control() -> None:
    sup = make()
    idle = [sup.step(k * T) for k in range(1, 6)]
    for r in idle:
        assert r.torques == (0.0, 0.0) and r.cmd is None
        assert r.unsafe_reason == "no odometry yet, no line features yet"
    s = idle[-1].state
    assert s["active"] == 0.0 and s["stale_odometry"] == 1.0 and s["stale_features"] == 1.0
    assert s["odometry_age"] == math.inf and math.isnan(s["frame_stamp"])
    assert texts(idle) == ["holding zero torque, adaptation frozen: no odometry yet, "
                           "no line features yet"]
    active = run(sup, 10, 40)
    last = active[-1]
    assert last.unsafe_reason is None and last.torques != (0.0, 0.0)
    assert texts(active) == ["valid features and odometry: controlling"]
    assert tuple(last.state) == STATE_NAMES and STATE_NAMES[:len(STATE_FIELDS)] == STATE_FIELDS
    s = last.state
    assert s["active"] == 1.0 and s["line_lost"] == 0.0 and s["bad_value"] == 0.0
    assert s["frame_stamp"] == 0.4 and s["frame_age"] == 0.0
    assert (s["tau_left"], s["tau_right"]) == last.torques
    assert all(math.isfinite(x) for r in active for x in r.torques)


def test_a_first_step_with_data_logs_controlling_once() -> None:
    sup = make()
    assert texts(run(sup, 10, 20)) == ["valid features and odometry: controlling"]


def test_prediction_between_frames_uses_odometry() -> None:
    sup = make(mode="dynamic", gamma=1.0)
    s = run(sup, 10, 19, v=1.0, w=0.5, rho=0.2, theta=0.1)[-1].state
    dt = 0.09  # frame at 0.1 s, now 0.19 s
    assert s["theta"] == pytest.approx(0.1 - 0.5 * dt, abs=1e-9)
    assert s["rho"] == pytest.approx(0.2 + (math.cos(0.1 - 0.5 * dt) - math.cos(0.1)) / 0.5,
                                     abs=1e-9)


def test_line_lost_steers_on_the_prediction_then_brakes_and_resumes() -> None:
    sup = make(feature_timeout=0.5)
    results = run(sup, 10, 30)
    assert results[-1].unsafe_reason is None
    lost = run(sup, 31, 40, rho=math.nan, theta=math.nan, confidence=0.0)
    frozen = sup.controller.estimates
    assert lost[-1].state["line_lost"] == 1.0 and lost[-1].state["adapting"] == 0.0
    lost += run(sup, 41, 90, rho=math.nan, theta=math.nan, confidence=0.0)
    at_60 = lost[60 - 31]  # within the timeout of the last valid frame (0.3 s)
    assert at_60.state["active"] == 1.0 and at_60.torques != (0.0, 0.0)
    assert at_60.state["adapting"] == 0.0
    last = lost[-1]
    assert last.unsafe_reason == "no line in view for 0.5 s" and sup.mode == "brake"
    # odometry still says 0.3 m/s: the stop's velocity loop brakes (both wheels backwards)
    assert last.torques[0] < 0.0 and last.torques[1] < 0.0 and last.state["u_com"] < 0.0
    assert last.state["braking"] == 1.0 and last.state["v_d_dot"] == -1.0  # the ramp to rest
    assert last.state["v_d"] == pytest.approx(0.3 - 1.0 * 0.1, abs=0.011)  # stop at ~0.8 s
    assert last.state["line_lost"] == 1.0 and last.state["active"] == 0.0
    assert last.state["stale_features"] == 0.0  # the line is lost, not the detector
    assert sup.controller.estimates == frozen
    assert sup.predictor.anchor.stamp == 0.3 and sup.frame_stamp == 0.9  # no-line: no anchor
    resumed = run(sup, 91, 110)
    assert resumed[-1].state["active"] == 1.0 and resumed[-1].state["line_lost"] == 0.0
    log = texts(results + lost + resumed)
    assert log.count("braking to rest at 1.0 m/s^2 and holding, adaptation frozen: no line in "
                     "view for 0.5 s") == 1
    assert log.count("valid features and odometry: controlling") == 2  # start-up, on leaving


@pytest.mark.parametrize("confidence", [0.3, 0.0, math.nan])
def test_low_or_invalid_confidence_counts_as_no_line(confidence) -> None:
    sup = make(confidence_threshold=0.6 if confidence == 0.3 else 0.0)
    run(sup, 10, 29)
    before = sup.controller.estimates
    assert sup.on_odometry(0.3, 0.3, 0.0, 0.3) is None
    assert sup.on_features(0.3, 0.2, 0.1, confidence, 0.3) is None
    assert sup.line_lost and sup.frame_stamp == 0.3
    s = sup.step(0.3).state
    assert s["line_lost"] == 1.0 and s["adapting"] == 0.0 and s["active"] == 1.0
    assert sup.controller.estimates == before
    assert sup.predictor.anchor.stamp == 0.2  # the frame was not used


def test_stale_odometry_and_stale_features_stop_and_recover() -> None:
    sup = make(odometry_timeout=0.1, feature_timeout=0.5)
    run(sup, 10, 20)
    last = run(sup, 21, 39, odom=False)[-1]  # odometry stops, frames go on
    assert last.torques == (0.0, 0.0) and last.unsafe_reason == "odometry older than 0.1 s"
    assert last.state["stale_odometry"] == 1.0 and last.state["stale_features"] == 0.0
    assert last.state["odometry_age"] == pytest.approx(0.19)
    assert math.isfinite(last.state["v"]) and math.isnan(last.state["e"])
    assert run(sup, 40, 45)[-1].state["active"] == 1.0
    for k, r in enumerate(run(sup, 46, 119, frames=False), start=46):  # frames stop at 0.4 s
        assert r.state["active"] == float(k * T - 0.4 <= 0.5 + 1e-9), k
    assert r.state["braking"] == 1.0 and r.state["stale_features"] == 1.0
    assert r.torques[0] < 0.0 and r.torques[1] < 0.0  # odometry fresh: a controlled stop
    assert r.unsafe_reason == "line features older than 0.5 s"
    assert run(sup, 120, 125)[-1].state["active"] == 1.0


def test_non_finite_input_is_ignored_with_a_reason() -> None:
    sup = make()
    run(sup, 10, 20)
    anchor, odom = sup.predictor.anchor, (sup.odometry_stamp, sup.twist)
    assert "non-finite twist" in sup.on_odometry(0.21, math.nan, 0.0, 0.21)
    assert "non-finite twist" in sup.on_odometry(0.21, 0.1, math.inf, 0.21)
    assert "non-finite stamp" in sup.on_odometry(math.nan, 0.1, 0.0, 0.21)
    assert "but non-finite" in sup.on_features(0.21, math.inf, 0.1, 1.0, 0.21)
    assert "but non-finite" in sup.on_features(0.21, 0.1, math.nan, 0.9, 0.21)
    assert "non-finite stamp" in sup.on_features(math.inf, 0.1, 0.1, 0.9, 0.21)
    assert sup.predictor.anchor == anchor and (sup.odometry_stamp, sup.twist) == odom
    r = sup.step(0.21)
    assert all(math.isfinite(x) for x in r.torques) and r.state["active"] == 1.0


def test_backwards_and_future_stamps_are_ignored() -> None:
    sup = make(future_stamp_tolerance=0.05)
    run(sup, 10, 30)
    anchor, now = sup.predictor.anchor, 0.3
    assert "older than the last frame by 0.050 s" in sup.on_features(0.25, 0.9, 0.5, 1.0, now)
    assert "went backwards by 0.200 s" in sup.on_odometry(0.1, 5.0, 5.0, now)
    assert "0.100 s in the future" in sup.on_features(0.4, 0.9, 0.5, 1.0, now)
    assert "0.100 s in the future" in sup.on_odometry(0.4, 5.0, 5.0, now)
    assert sup.predictor.anchor == anchor
    assert sup.odometry_stamp == 0.3 and sup.twist == (0.3, 0.0)
    # within the tolerance is accepted (lockstep publishes sensors just before the clock)
    assert sup.on_features(0.33, 0.25, 0.1, 1.0, now) is None
    assert sup.predictor.anchor.stamp == 0.33


def test_time_jumping_backwards_resets_the_buffers() -> None:
    sup = make()
    run(sup, 10, 30)
    r = sup.step(0.02)  # simulator restarted
    assert r.torques == (0.0, 0.0)
    assert texts([r])[0] == ("clock jumped backwards (0.300 -> 0.020 s; simulator restarted?): "
                             "dropping buffered odometry and frames")
    assert sup.predictor.anchor is None and sup.odometry_stamp is None
    assert sup.frame_stamp is None and sup.twist == (0.0, 0.0)
    assert sup.predictor.odometry_span is None
    assert run(sup, 10, 15)[-1].state["active"] == 1.0


def test_out_of_order_burst_still_gives_one_finite_result_per_step() -> None:
    sup = make()
    run(sup, 10, 12)
    for j in range(200):
        stamp = 0.12 + j * 5e-5
        assert sup.on_odometry(stamp, 0.3 + 1e-3 * j, 0.01 * j, 0.12 + 200 * 5e-5) is None
        if j % 20 == 0:
            sup.on_features(stamp, 0.2, 0.1, 1.0, 0.13)
    results = [sup.step(k * T) for k in range(13, 33)]
    assert all(math.isfinite(x) for r in results for x in r.torques)


def test_a_value_error_in_the_law_gives_zero_torque_and_a_throttled_warning() -> None:
    sup = make()
    run(sup, 10, 20)
    assert sup.on_odometry(0.21, 1e200, 0.0, 0.21) is None  # finite, but the law overflows
    r = sup.step(0.21)
    assert r.torques == (0.0, 0.0) and r.state["bad_value"] == 1.0 and r.state["active"] == 0.0
    (notice,) = r.notices
    assert notice.throttled and notice.warning
    assert notice.text.startswith("control step failed, holding zero torque: control law failed")
    last = run(sup, 22, 25)[-1]
    assert last.state["bad_value"] == 0.0 and last.state["active"] == 1.0


def test_kinematic_modes_command_v_d_and_w_and_zero_when_unsafe() -> None:
    sup = make(mode="kinematic", v_d=0.7)
    assert sup.step(T).cmd == (0.0, 0.0)
    r = run(sup, 10, 20)[-1]
    v, w = r.cmd
    assert v == 0.7 and w == r.state["w_cmd"] and w != 0.0
    assert run(make(mode="dynamic"), 10, 20)[-1].cmd is None


def test_ramp_profile_feeds_v_d_and_its_derivative_and_restarts_after_a_stop() -> None:
    sup = make(profile="ramp", accel_limit=0.5, v_d=2.0)
    s = run(sup, 10, 30, v=0.0)[-1].state  # started at the first active period (0.1 s)
    assert s["v_d"] == pytest.approx(0.5 * 0.2) and s["v_d_dot"] == 0.5
    run(sup, 31, 50, odom=False)  # odometry stale: stop
    s = run(sup, 51, 60, v=0.4)[-1].state  # resumes at 0.52 s from the measured 0.4 m/s
    assert s["v_d"] == pytest.approx(0.4 + 0.5 * 0.08)
    # a new profile restarts at once, from the current speed
    sup.reconfigure(PARAMETERS.build(dict(profile="ramp", accel_limit=1.0, v_d=2.0)))
    s = run(sup, 61, 61, v=0.4)[-1].state
    assert s["v_d"] == 0.4 and s["v_d_dot"] == 1.0


def test_reconfigure_applies_gains_and_mode_and_keeps_or_resets_the_estimates() -> None:
    sup = make()
    run(sup, 10, 20)
    adapted = sup.controller.estimates
    assert adapted != sup.controller.config.initial_estimates
    assert not sup.reconfigure(sup.config)
    assert sup.reconfigure(PARAMETERS.build(dict(k_theta=2.0, mode="kinematic")))
    assert sup.controller.config.gains.k_theta == 2.0 and sup.is_kinematic
    assert sup.controller.estimates == adapted
    assert run(sup, 21, 22)[-1].cmd is not None
    new = PARAMETERS.build(dict(mass=12.0, odometry_history=0.5))
    assert sup.reconfigure(new)
    assert sup.controller.estimates == new.controller.initial_estimates
    assert sup.predictor.history == 0.5 and sup.settings == new.settings
    settings_only = replace(new, settings=replace(new.settings, feature_timeout=1.0))
    assert not sup.reconfigure(settings_only) and sup.settings.feature_timeout == 1.0


def test_saturated_torques_freeze_adaptation() -> None:
    sup = make(torque_limit=0.01)
    s = run(sup, 10, 20, rho=1.0, theta=0.7)[-1].state
    assert s["active"] == 1.0 and s["saturated"] == 1.0 and s["adapting"] == 0.0
    assert max(abs(s["tau_left"]), abs(s["tau_right"])) == pytest.approx(0.01)
    assert sup.controller.estimates == sup.controller.config.initial_estimates


def test_defaults_of_the_parameters_and_of_the_dataclasses_agree_where_shared() -> None:
    config = PARAMETERS.build()
    assert config.settings == SupervisorSettings() and config.profile == SupervisorConfig().profile
    assert config.controller.mode.value == PARAMETERS["mode"].default


@pytest.mark.parametrize("values, match", [
    (dict(estimate_min_ratio=1.0), "min_ratio < 1 < max_ratio"),
    (dict(mode="pid"), "mode: must be one of"),
    (dict(profile="sine"), "profile: must be one of"),
    (dict(theta_a=3.0), r"theta_a: must be in \[0.001, 1.5707"),
    (dict(k_theta=math.nan), "k_theta: must be finite"),
    (dict(gamma="one"), "gamma: must be of type double"),
    (dict(control_period=0.0), r"control_period: must be in \[0.002, 1"),
    (dict(control_period=0.0001), r"control_period: must be in \[0.002, 1"),
    (dict(frame_rate=30.0), "frame_rate: unknown parameter"),
])
def test_invalid_parameters_are_rejected_with_the_field_named(values, match) -> None:
    with pytest.raises(ValueError, match=match):
        PARAMETERS.build(values)


@pytest.mark.parametrize("values, match", [
    (dict(feature_timeout=0.0), r"feature_timeout: must be in \[0.001, 60"),
    (dict(odometry_history=-1.0), r"odometry_history: must be in \[0.05, 60"),
    (dict(confidence_threshold=1.5), r"confidence_threshold: must be in \[0.0, 1.0\]"),
    (dict(future_stamp_tolerance=-0.1), r"future_stamp_tolerance: must be in \[0.0, 10"),
    (dict(future_stamp_tolerance=math.inf), "future_stamp_tolerance: must be finite"),
    (dict(stop_mode="coast"), "stop_mode: must be one of"),
    (dict(feature_timeout="1"), "feature_timeout: must be of type double"),
])
def test_invalid_settings_raise_value_error(values, match) -> None:
    with pytest.raises(ValueError, match=match):
        SupervisorSettings(**values)
