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


"""The controller's watchdogs: odometry age, feature age, the node's clock."""
from __future__ import annotations

import math

from visionpf_ros.core.control.watchdogs import (ClockStandstill, ClockWatchdog, FeatureWatchdog,
                                                 OdometryWatchdog)


def test_odometry_is_usable_up_to_the_timeout() -> None:
    watch = OdometryWatchdog(0.1)
    assert watch.why_unusable(None, 1.0) == "no odometry yet" and watch.stale(None, 1.0)
    assert watch.age(None, 1.0) == math.inf
    assert watch.why_unusable(0.95, 1.0) is None and not watch.stale(0.95, 1.0)
    assert watch.why_unusable(0.9, 1.0) is None  # exactly the timeout: still usable
    assert watch.why_unusable(0.85, 1.0) == "odometry older than 0.1 s"
    assert watch.stale(0.85, 1.0) and watch.age(0.85, 1.0) == 1.0 - 0.85
    watch.timeout = 0.5
    assert watch.why_unusable(0.85, 1.0) is None


def test_features_tell_a_lost_line_from_a_silent_detector() -> None:
    watch = FeatureWatchdog(0.5)
    assert watch.why_unusable(None, False, 1.0) == "no line features yet"
    assert watch.why_unusable(None, True, 1.0) == "no line in view"
    assert watch.why_unusable(0.7, True, 1.0) is None  # steer on the prediction meanwhile
    assert watch.why_unusable(0.4, False, 1.0) == "line features older than 0.5 s"
    assert watch.why_unusable(0.4, True, 1.0) == "no line in view for 0.5 s"
    # the stale_features flag is the silent detector only
    assert watch.stale(0.4, False, 1.0) and not watch.stale(0.4, True, 1.0)
    assert watch.stale(None, False, 1.0) and not watch.stale(0.7, False, 1.0)
    assert watch.age(None, 1.0) == math.inf and watch.age(0.7, 1.0) == 1.0 - 0.7


def test_the_clock_counts_as_lost_after_two_silent_checks() -> None:
    watch = ClockWatchdog(1.0)
    assert watch.check(100.0) is None  # the first check starts the watch
    assert watch.check(100.9) is None
    assert watch.check(101.1) is None  # silent once: one stall of the process is not enough
    assert watch.check(101.11) == ClockStandstill(101.11 - 100.0, first=True)
    assert watch.lost
    assert watch.check(101.12) == ClockStandstill(101.12 - 100.0, first=False)


def test_a_single_stall_is_forgiven_when_the_clock_moves_again() -> None:
    watch = ClockWatchdog(1.0)
    watch.check(0.0)
    assert watch.check(1.5) is None  # suspect
    watch.alive(1.6)
    assert watch.check(1.61) is None and not watch.lost
    assert watch.check(2.7) is None  # suspect again, not lost
    assert not watch.lost


def test_clock_messages_and_ticks_keep_it_alive() -> None:
    watch = ClockWatchdog(1.0)
    watch.check(0.0)
    for k in range(1, 50):
        watch.alive(0.5 * k)
        assert watch.check(0.5 * k + 0.9) is None
    assert not watch.lost


def test_a_tick_ends_the_standstill_once() -> None:
    watch = ClockWatchdog(0.1)
    watch.check(0.0)
    watch.check(0.2)
    assert watch.check(0.21).first
    assert watch.resume() and not watch.lost
    assert not watch.resume()  # the clock was running already
    watch.alive(0.3)
    assert watch.check(0.31) is None


def test_a_new_timeout_applies_to_the_next_check() -> None:
    watch = ClockWatchdog(1.0)
    watch.check(0.0)
    assert watch.check(0.5) is None
    watch.timeout = 0.2
    assert watch.check(0.5) is None  # silent once
    assert watch.check(0.51) == ClockStandstill(0.51, first=True)
