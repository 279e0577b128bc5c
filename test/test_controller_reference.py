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

"""Speed profile of the controller (visionpf_ros.core.control.reference)."""
from __future__ import annotations

import math

import pytest

from visionpf_ros.core.control.reference import ProfileKind, SpeedProfile


def test_constant_profile_is_constant_with_zero_derivative() -> None:
    prof = SpeedProfile(0.5)
    for t in (0.0, 0.3, 100.0):
        ref = prof.reference(t, v_start=1.7)
        assert ref.v_d == 0.5 and ref.v_d_dot == 0.0


def test_ramp_rises_at_the_limit_then_holds() -> None:
    prof = SpeedProfile(2.0, "ramp", accel_limit=0.5)
    assert prof.kind is ProfileKind.RAMP
    assert prof.reference(0.0).v_d == 0.0
    mid = prof.reference(1.0)
    assert mid.v_d == pytest.approx(0.5) and mid.v_d_dot == pytest.approx(0.5)
    assert prof.reference(4.0 - 1e-9).v_d_dot == 0.5  # 2 m/s at 0.5 m/s^2: 4 s
    end = prof.reference(4.0 + 1e-9)
    assert end.v_d == 2.0 and end.v_d_dot == 0.0
    # the integral of v_d_dot matches v_d
    dt, v = 1e-3, 0.0
    for k in range(6000):
        v += dt * prof.reference(k * dt).v_d_dot
    assert v == pytest.approx(2.0, abs=2e-3)


def test_ramp_from_a_start_speed_goes_down_too() -> None:
    prof = SpeedProfile(0.5, ProfileKind.RAMP, accel_limit=1.0)
    ref = prof.reference(0.5, v_start=1.5)
    assert ref.v_d == pytest.approx(1.0) and ref.v_d_dot == pytest.approx(-1.0)
    assert prof.reference(2.0, v_start=1.5).v_d == 0.5


def test_negative_speed_ramp() -> None:
    prof = SpeedProfile(-1.0, "ramp", accel_limit=0.5)
    ref = prof.reference(1.0)
    assert ref.v_d == pytest.approx(-0.5) and ref.v_d_dot == pytest.approx(-0.5)
    assert ref.travel_sign == -1


@pytest.mark.parametrize("kwargs, match", [
    (dict(v_d=math.nan), "v_d must be finite"),
    (dict(v_d=0.5, accel_limit=0.0), "accel_limit must be > 0"),
    (dict(v_d=0.5, accel_limit=-1.0), "accel_limit must be > 0"),
    (dict(v_d=0.5, kind="sine"), "profile must be one of"),
])
def test_invalid_profiles_raise_value_error(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        SpeedProfile(**kwargs)


def test_invalid_arguments_raise_value_error() -> None:
    with pytest.raises(ValueError, match="elapsed must be >= 0"):
        SpeedProfile(0.5).reference(-1.0)
    with pytest.raises(ValueError, match="v_start must be finite"):
        SpeedProfile(0.5, "ramp").reference(1.0, v_start=math.inf)
