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

"""The node-health core without DDS: trackers, the status builder and each node's decisions."""
from __future__ import annotations

import math

import pytest

from visionpf_ros.core.monitoring import health
from visionpf_ros.core.monitoring.health import (ERROR, OK, WARN, Accumulator, RateTracker,
                                                 StatusBuilder, controller_status, detector_status,
                                                 key_values, recorder_status, simulator_status)


def test_rate_tracker_rate_and_jitter_over_windows():
    r = RateTracker()
    empty = r.window(0.0)
    assert empty.count == 0 and math.isnan(empty.rate) and empty.since_last == math.inf
    for i in range(11):  # 10 Hz with one late tick
        r.tick(0.1 * i + (0.05 if i == 5 else 0.0))
    w = r.window(1.0)
    assert w.count == 11 and w.rate == pytest.approx(11.0)
    assert w.mean_interval == pytest.approx(0.1)
    assert w.max_interval == pytest.approx(0.15)
    assert w.std_interval > 0.0 and w.since_last == pytest.approx(0.0)
    # next window starts at the previous window's end
    r.tick(1.5)
    w2 = r.window(2.0)
    assert w2.count == 1 and w2.duration == pytest.approx(1.0) and w2.rate == pytest.approx(1.0)
    assert w2.max_interval == pytest.approx(0.5) and w2.since_last == pytest.approx(0.5)
    assert r.total == 12


def test_accumulator_windows():
    a = Accumulator()
    for x in (1.0, 3.0, 2.0):
        a.add(x)
    w = a.window()
    assert (w.count, w.mean, w.max, w.last) == (3, 2.0, 3.0, 2.0)
    w = a.window()
    assert w.count == 0 and math.isnan(w.mean) and w.last == 2.0


def test_builder_message_names_the_worst_problems():
    b = StatusBuilder("n: t").add("x", 0.123456).add("flag", True).add("n", 3)
    assert b.build().level == OK and b.build().message == "OK"
    b.warn("w1").error("e1").warn("w2").error("e2")
    s = b.build()
    assert s.level == ERROR and s.message == "e1; e2"
    assert key_values(s) == {"x": "0.1235", "flag": "true", "n": "3"}
    with pytest.raises(KeyError, match="missing"):
        s.value("missing")


def _frames(count=10, since_last=0.05):
    return health.RateStats(count, 1.0, float(count), 0.1, 0.0, 0.1, since_last)


def _detector(last_found, reason="", camera_problem="", since_last=0.05):
    acc = health.AccStats(10, 0.0015, 0.002, 0.9)
    return detector_status("line_detector: line detection", _frames(since_last=since_last),
                           acc, acc, 10 if last_found else 0, last_found, reason,
                           camera_problem)


def test_detector_warns_while_the_line_is_lost_and_clears_when_it_returns():
    ok = _detector(True)
    assert ok.level == OK and ok.message == "line in view"
    assert ok.value("line in view") == "true" and ok.value("frame rate [Hz]") == "10"
    assert ok.value("processing mean [ms]") == "1.5"
    lost = _detector(False, "no tape pixels above the threshold")
    assert lost.level == WARN and lost.message == "no line: no tape pixels above the threshold"
    assert lost.value("last no-line reason") == "no tape pixels above the threshold"
    assert _detector(True, "old reason").level == OK


def test_detector_no_images_and_bad_camera_info():
    assert _detector(None).message == "no image received yet"
    silent = _detector(True, since_last=5.0)
    assert silent.level == WARN and silent.message == "no image for 5.0 s"
    bad = _detector(False, "no CameraInfo", camera_problem="no CameraInfo received")
    assert bad.level == ERROR and bad.message == "no CameraInfo received"
    # before any image, a missing CameraInfo is not (yet) an error
    assert _detector(None, camera_problem="no CameraInfo received").level == WARN


def test_recorder_levels():
    stats = _frames(100)
    base = dict(name="recorder: recording", messages=stats, bytes_received=1000,
                bytes_on_disk=500, topics=3, lost_total=0, lost_new=0, write_errors=0,
                backlog=0, writer_error="", closed=False, path="b/b_0.mcap")
    s = recorder_status(**base)
    assert s.level == OK and s.value("bytes received") == "1000" and s.value("topics") == "3"
    assert recorder_status(**{**base, "lost_total": 5, "lost_new": 5}).message == \
        "5 messages dropped in the last window"
    assert recorder_status(**{**base, "lost_total": 5}).level == OK  # old drops only count
    assert recorder_status(**{**base, "write_errors": 2}).level == ERROR
    assert recorder_status(**{**base, "closed": True}).message == "bag closed"


def _controller(**kw):
    ticks = kw.pop("ticks", health.RateStats(100, 1.0, 100.0, 0.01, 1e-4, 0.0102, 0.0))
    args = dict(name="controller: control", state="active", ticks=ticks, period=0.01,
                unsafe_reason=None, odometry_age=0.01, frame_age=0.05, saturated=0,
                adapting=100, mode="adaptive", estimates={"gamma": 0.5, "q1": 0.25})
    args.update(kw)
    return controller_status(**args)


def test_controller_levels_and_values():
    s = _controller()
    assert s.level == OK and s.message == "controlling"
    assert s.value("tick rate [Hz]") == "100" and s.value("adaptation") == "on"
    assert s.value("estimate gamma") == "0.5" and s.value("safety") == "ok"
    assert s.value("tick period max [ms]") == "10.2"
    assert _controller(state="inactive").message == "inactive: zero torque"
    assert _controller(unsafe_reason="no odometry yet").message == \
        "zero torque: no odometry yet"
    slow = _controller(ticks=health.RateStats(30, 1.0, 30.0, 0.033, 0.01, 0.05, 0.0))
    assert slow.level == WARN and "tick rate 30 Hz (expected 100 Hz)" in slow.message
    assert "ms late" in slow.message
    assert _controller(adapting=0).value("adaptation") == "off"


def test_simulator_real_time_factor_and_waits():
    s = simulator_status("sim_node: simulation", "lockstep", 12.0, 5.0, 1.0, 10, 500, 0, 0.2,
                         False)
    assert s.level == OK and s.value("real-time factor") == "5"
    assert s.value("lockstep wait [% of wall]") == "20" and s.message == "running"
    late = simulator_status("sim_node: simulation", "lockstep", 12.0, 5.0, 1.0, 10, 500, 2,
                            0.2, False)
    assert late.level == WARN and late.message.startswith("2 lockstep timeouts")
