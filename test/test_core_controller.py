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

"""The stateful controller: modes, projection of the estimates, freezing, bad input."""
import math
from dataclasses import replace

import pytest
from hypothesis import given
from hypothesis import strategies as st

from visionpf_ros.core.control.approach import ApproachAngle
from visionpf_ros.core.control.controller import (STATE_FIELDS, ControllerConfig, Mode,
                                                  PathFollowingController, zero_output_state)
from visionpf_ros.core.control.laws import Estimates, Gains, Measurement, Reference
from visionpf_ros.core.control.robot import RobotParams

REF = Reference(0.5)


def test_every_mode_gives_finite_torques_and_the_same_state_labels():
    for mode in Mode:
        ctl = PathFollowingController(ControllerConfig(mode=mode))
        out = ctl.step(1.4, 0.78, 0.2, 0.1, REF, 0.01)
        assert tuple(out.state) == STATE_FIELDS
        assert math.isfinite(out.tau_left) and math.isfinite(out.tau_right)
    assert tuple(zero_output_state(ctl.estimates)) == STATE_FIELDS


def test_only_adaptive_modes_adapt():
    for mode, adapts in [(Mode.KINEMATIC, False), (Mode.DYNAMIC, False),
                         (Mode.KINEMATIC_ADAPTIVE, True), (Mode.ADAPTIVE, True)]:
        ctl = PathFollowingController(ControllerConfig(mode=mode))
        before = ctl.estimates
        out = ctl.step(1.0, 0.5, 0.4, 0.0, REF, 0.01)
        assert out.adapted == adapts
        assert (ctl.estimates != before) == adapts


def test_adaptation_freezes_on_request_and_while_saturated():
    ctl = PathFollowingController(ControllerConfig())
    before = ctl.estimates
    assert not ctl.step(1.0, 0.5, 0.4, 0.0, REF, 0.01, adapt=False).adapted
    assert ctl.estimates == before
    tiny = PathFollowingController(ControllerConfig(torque_limit=1e-3))
    out = tiny.step(1.0, 0.5, 0.4, 0.0, REF, 0.01)
    assert out.saturated and not out.adapted and tiny.estimates == tiny.config.initial_estimates
    assert max(abs(out.tau_left), abs(out.tau_right)) <= 1e-3


@given(st.floats(-1.5, 1.5), st.floats(-3, 3), st.floats(-3, 3), st.floats(-5, 5))
def test_estimates_stay_inside_the_projection_bounds(rho, theta, v, w):
    cfg = ControllerConfig(estimate_min_ratio=0.5, estimate_max_ratio=2.0, torque_limit=1e6)
    ctl = PathFollowingController(cfg)
    for _ in range(20):
        out = ctl.step(rho, theta, v, w, REF, 1.0)  # huge steps push against the bounds
        assert math.isfinite(out.tau_left) and math.isfinite(out.tau_right)
    for x, x0 in zip(ctl.estimates.as_tuple(), cfg.initial_estimates.as_tuple()):
        assert 0.5 * x0 - 1e-12 <= x <= 2.0 * x0 + 1e-12


def test_reconfigure_keeps_estimates_for_gain_changes_and_resets_for_a_new_model():
    ctl = PathFollowingController(ControllerConfig())
    ctl.step(1.0, 0.5, 0.4, 0.0, REF, 0.01)
    adapted = ctl.estimates
    ctl.reconfigure(replace(ctl.config, gains=Gains(k_theta=2.0)))
    assert ctl.estimates == adapted
    ctl.reconfigure(replace(ctl.config, robot=RobotParams(mass=12.0)))
    assert ctl.estimates == Estimates.from_model(RobotParams(mass=12.0), 1.0)


def test_offset_camera_features_are_converted_with_the_gamma_estimate():
    ctl = PathFollowingController(ControllerConfig(gamma=2.0, camera_d=0.3))
    assert ctl.config.mount.gamma == 2.0
    rho0, theta0 = ctl.centred_features(1.0, 0.4)
    assert theta0 == pytest.approx(0.4)
    assert rho0 == pytest.approx(1.0 - 2.0 * 0.3 * math.sin(0.4))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_raise_value_error(bad):
    ctl = PathFollowingController(ControllerConfig())
    for args in [(bad, 0.1, 0.2, 0.0), (0.1, bad, 0.2, 0.0), (0.1, 0.1, bad, 0.0),
                 (0.1, 0.1, 0.2, bad)]:
        with pytest.raises(ValueError, match="must be finite"):
            ctl.step(*args, REF, 0.01)
    with pytest.raises(ValueError, match="v_d must be finite"):
        Reference(bad)
    with pytest.raises(ValueError, match="rho must be finite"):
        Measurement(bad, 0, 0, 0)


@pytest.mark.parametrize("make, match", [
    (lambda: ApproachAngle(theta_a=0.0), r"theta_a must be in \(0, pi/2\]"),
    (lambda: ApproachAngle(theta_a=math.pi / 2 + 1e-6), r"theta_a must be in \(0, pi/2\]"),
    (lambda: ApproachAngle(k_delta=0.0), "k_delta must be > 0"),
    (lambda: Gains(k_theta=0.0), "k_theta must be > 0"),
    (lambda: Gains(k_w=-1.0), "k_w must be > 0"),
    (lambda: Gains(lambda_gamma=0.0), "lambda_gamma must be > 0"),
    (lambda: Gains(lambda_q=(1.0, 1.0, 1.0)), "lambda_q needs 4 gains"),
    (lambda: Gains(lambda_q=(1.0, 1.0, -1.0, 1.0)), r"lambda_q\[2\] must be > 0"),
    (lambda: RobotParams(mass=0.0), "mass must be > 0"),
    (lambda: RobotParams(wheel_radius=math.nan), "wheel_radius must be finite"),
    (lambda: Estimates(1.0, 1.0, 1.0, 1.0, 0.0), "q4 must be > 0"),
    (lambda: ControllerConfig(gamma=-1.0), "gamma must be > 0"),
    (lambda: ControllerConfig(torque_limit=0.0), "torque_limit must be > 0"),
    (lambda: ControllerConfig(estimate_min_ratio=1.5), "min_ratio < 1 < max_ratio"),
    (lambda: ControllerConfig(camera_d=-0.1), "d must be >= 0"),
    (lambda: ControllerConfig(camera_beta=math.inf), "beta must be finite"),
    (lambda: Mode.parse("turbo"), "mode must be one of"),
    (lambda: PathFollowingController(ControllerConfig()).step(0, 0, 0, 0, REF, 0.0),
     "dt must be > 0"),
])
def test_invalid_parameters_raise_value_error(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_huge_finite_inputs_raise_value_error_not_overflow():
    ctl = PathFollowingController(ControllerConfig())
    with pytest.raises(ValueError, match="control law failed"):
        ctl.step(0.5, 0.5, 1e200, 1e200, REF, 0.01)
