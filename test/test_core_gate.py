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


"""The controller's input gate: which odometry and frames it takes, and why not."""
from __future__ import annotations

import math
from dataclasses import replace

import pytest

from visionpf_ros.core.control.gate import FrameVerdict, InputGate
from visionpf_ros.core.control.supervisor import SupervisorSettings


def gate(**values) -> InputGate:
    return InputGate(SupervisorSettings(**values))


def test_odometry_is_taken_in_stamp_order_and_not_from_the_future() -> None:
    g = gate(future_stamp_tolerance=0.05)
    assert g.odometry_stamp is None
    assert g.admit_odometry(0.3, 0.3, 0.0, 0.3) is None and g.odometry_stamp == 0.3
    assert g.admit_odometry(0.3, 0.3, 0.0, 0.3) is None  # a repeated stamp is not older
    assert "went backwards by 0.200 s" in g.admit_odometry(0.1, 0.3, 0.0, 0.3)
    assert "0.100 s in the future" in g.admit_odometry(0.4, 0.3, 0.0, 0.3)
    assert g.admit_odometry(0.34, 0.3, 0.0, 0.3) is None  # within the tolerance
    assert g.odometry_stamp == 0.34


@pytest.mark.parametrize("stamp, v, w, match", [
    (0.1, math.nan, 0.0, "non-finite twist"),
    (0.1, 0.0, math.inf, "non-finite twist"),
    (math.nan, 0.0, 0.0, "non-finite stamp"),
])
def test_non_finite_odometry_is_ignored(stamp, v, w, match) -> None:
    g = gate()
    assert match in g.admit_odometry(stamp, v, w, 0.1)
    assert g.odometry_stamp is None


def test_the_future_hint_says_when_no_clock_came() -> None:
    assert "no /clock received yet" in gate().admit_odometry(0.5, 0.0, 0.0, 0.0)
    assert "check use_sim_time" in gate().admit_odometry(0.5, 0.0, 0.0, 0.1)


def test_valid_frames_and_no_line_frames_are_accepted_in_stamp_order() -> None:
    g = gate(confidence_threshold=0.5)
    assert g.admit_frame(0.1, 0.2, 0.1, 0.9, 0.1) == FrameVerdict()
    assert g.admit_frame(0.2, math.nan, math.nan, 0.0, 0.2) == FrameVerdict(no_line=True)
    assert g.frame_stamp == 0.2
    verdict = g.admit_frame(0.15, 0.2, 0.1, 0.9, 0.2)
    assert "older than the last frame by 0.050 s" in verdict.rejected
    assert g.frame_stamp == 0.2


@pytest.mark.parametrize("confidence", [0.3, 0.0, math.nan])
def test_low_zero_or_nan_confidence_means_no_line(confidence) -> None:
    assert gate(confidence_threshold=0.5).admit_frame(0.1, 0.2, 0.1, confidence, 0.1).no_line
    assert gate(confidence_threshold=0.0).admit_frame(0.1, 0.2, 0.1, confidence, 0.1).no_line \
        == (confidence != 0.3)


@pytest.mark.parametrize("rho, theta, confidence, kappa, match", [
    (0.2, 0.1, 5.0, 0.0, "confidence 5.0 outside [0, 1]"),
    (0.2, 0.1, -0.1, 0.0, "outside [0, 1]"),
    (math.inf, 0.1, 0.9, 0.0, "but non-finite"),
    (0.2, math.nan, 0.9, 0.0, "but non-finite"),
    (0.2, 0.1, 0.9, math.nan, "but non-finite"),
    (4e7, 0.1, 0.9, 0.0, "|rho| = 4e+07 above rho_limit 20.0"),
])
def test_implausible_frames_are_ignored(rho, theta, confidence, kappa, match) -> None:
    g = gate()
    verdict = g.admit_frame(0.1, rho, theta, confidence, 0.1, kappa)
    assert match in verdict.rejected and g.frame_stamp is None


def test_a_no_line_frame_may_carry_any_numbers() -> None:
    assert gate().admit_frame(0.1, 4e7, math.nan, 0.0, 0.1) == FrameVerdict(no_line=True)


def test_frames_with_a_non_finite_stamp_or_from_the_future_are_ignored() -> None:
    g = gate(future_stamp_tolerance=0.05)
    assert "non-finite stamp" in g.admit_frame(math.inf, 0.2, 0.1, 0.9, 0.1).rejected
    assert "0.100 s in the future" in g.admit_frame(0.2, 0.2, 0.1, 0.9, 0.1).rejected
    assert g.frame_stamp is None


def test_reset_forgets_the_stamps() -> None:
    g = gate()
    g.admit_odometry(0.3, 0.0, 0.0, 0.3)
    g.admit_frame(0.3, 0.2, 0.1, 0.9, 0.3)
    g.reset()
    assert g.odometry_stamp is None and g.frame_stamp is None
    assert g.admit_odometry(0.02, 0.0, 0.0, 0.02) is None  # a restarted simulator
    assert g.admit_frame(0.02, 0.2, 0.1, 0.9, 0.02) == FrameVerdict()


def test_new_settings_apply_to_the_next_decision() -> None:
    g = gate(rho_limit=20.0)
    assert g.admit_frame(0.1, 5.0, 0.1, 0.9, 0.1) == FrameVerdict()
    g.settings = replace(g.settings, rho_limit=1.0)
    assert "above rho_limit 1.0" in g.admit_frame(0.2, 5.0, 0.1, 0.9, 0.2).rejected


def test_unexpected_odometry_frames_are_reported_once_per_pair() -> None:
    g = gate(odometry_frame="odom", base_frame="base_link")
    assert g.check_odometry_frames("odom", "base_link") is None
    first = g.check_odometry_frames("map", "base_link")
    assert "'map' -> 'base_link', expected 'odom' -> 'base_link'" in first
    assert g.check_odometry_frames("map", "base_link") is None
    assert g.check_odometry_frames("odom", "base_footprint") is not None
