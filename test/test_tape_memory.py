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

"""The odometry memory of a forward camera (visionpf_ros/core/vision/tape_memory.py)."""
from __future__ import annotations

import math

import numpy as np

from visionpf_ros.core.vision.tape_memory import DeadReckoning, TapeMemory


def test_dead_reckoning_follows_a_circle_exactly() -> None:
    odom = DeadReckoning()
    for k in range(51):                      # 0.5 m/s, 0.5 rad/s: a 1 m circle, 50 Hz
        odom.add(0.02 * k, 0.5, 0.5)
    x, y, yaw = odom.pose_at(1.0)
    assert math.isclose(yaw, 0.5, abs_tol=1e-12)
    assert math.hypot(x - math.sin(0.5), y - (1.0 - math.cos(0.5))) < 1e-12


def test_a_sample_holds_from_its_stamp_whatever_the_arrival_order() -> None:
    stamps = [0.0, 0.02, 0.04, 0.06, 0.08, 0.10]
    speeds = [(0.3, 0.0), (0.3, 0.2), (0.4, 0.2), (0.4, -0.1), (0.2, 0.0), (9.0, 9.0)]
    ordered, shuffled = DeadReckoning(), DeadReckoning()
    for t, (v, w) in zip(stamps, speeds):
        ordered.add(t, v, w)
    for i in (3, 0, 5, 1, 4, 2):
        shuffled.add(stamps[i], *speeds[i])
    # the sample stamped 0.10 (9 m/s) holds only from 0.10 on: not in the pose at 0.10
    assert np.allclose(ordered.pose_at(0.10), shuffled.pose_at(0.10), atol=1e-15)
    assert 0.02 < ordered.pose_at(0.10)[0] < 0.04


def test_no_motion_known_no_pose() -> None:
    odom = DeadReckoning()
    assert odom.pose_at(1.0) is None         # no sample yet
    odom.add(1.0, 0.5, 0.0)
    assert odom.pose_at(0.9) is None         # before the first sample
    assert odom.pose_at(2.0) is None         # a second without odometry: motion unknown


def _drive(memory: TapeMemory, t0: float, t1: float, v: float, w: float = 0.0) -> None:
    for t in np.arange(t0, t1 + 1e-9, 0.02):
        memory.odometry.add(float(t), v, w)


def _view(path_xy: np.ndarray, pose: tuple[float, float, float], near: float, far: float
          ) -> np.ndarray:
    """Return the path's points a forward camera sees, in base_link: near < x < far."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    local = (path_xy - [x, y]) @ np.array([[c, -s], [s, c]])
    return local[(local[:, 0] > near) & (local[:, 0] < far)]


def test_the_tape_seen_ahead_is_carried_under_the_robot() -> None:
    # a straight tape along y = 0.03 (world); the robot drives along x at 0.5 m/s
    tape = np.column_stack((np.linspace(-1.0, 3.0, 801), np.full(801, 0.03)))
    memory = TapeMemory(0.5)
    _drive(memory, 0.0, 1.2, 0.5)
    for k in range(11):                       # frames at 10 Hz
        t = 0.1 * k
        seen = _view(tape, (0.5 * t, 0.0, 0.0), 0.17, 0.63)
        merged = memory.behind(t, seen, 0.05)
    # after 1 s: 0.5 m driven, so the tape from the view's near edge back to 0.33 m behind it
    assert merged[0, 0] < -0.1 and merged[-1, 0] > 0.6
    assert np.allclose(merged[:, 1], 0.03, atol=1e-9)
    # the view's first 2 widths (cut by its edge) come from memory instead: no point twice
    assert np.all(np.diff(merged[:, 0]) > 0.0)


def test_remembered_tape_that_does_not_join_the_view_is_forgotten() -> None:
    tape = np.column_stack((np.linspace(-1.0, 3.0, 801), np.zeros(801)))
    memory = TapeMemory(0.5)
    _drive(memory, 0.0, 1.2, 0.5)
    for k in range(5):
        memory.behind(0.1 * k, _view(tape, (0.05 * k, 0.0, 0.0), 0.17, 0.63), 0.05)
    # the next frame sees another tape 0.2 m to the left (or odometry slipped): no memory used
    other = _view(tape + [0.0, 0.2], (0.25, 0.0, 0.0), 0.17, 0.63)
    merged = memory.behind(0.5, other, 0.05)
    assert np.array_equal(merged, other)
    assert len(memory.recall(0.5)[0]) == len(other)   # remembered from now on: the new tape


def test_recall_gives_the_tape_and_its_end_when_none_is_in_view() -> None:
    # a tape that ends at x = 1.0, seen with its end in view
    tape = np.column_stack((np.linspace(-1.0, 1.0, 401), np.zeros(401)))
    memory = TapeMemory(0.5)
    _drive(memory, 0.0, 2.0, 0.5)
    seen = _view(tape, (0.5, 0.0, 0.0), 0.17, 0.63)
    memory.behind(1.0, seen, 0.05, end_beyond=0.0)
    points, end = memory.recall(1.5)        # 0.25 m later
    assert end == 0.0
    assert math.isclose(points[-1, 0], 1.0 - 0.75, abs_tol=1e-9)


def test_memory_off_or_without_odometry_leaves_the_view_alone() -> None:
    seen = np.column_stack((np.linspace(0.2, 0.6, 20), np.zeros(20)))
    off = TapeMemory(0.0)
    _drive(off, 0.0, 1.0, 0.5)
    assert np.array_equal(off.behind(0.5, seen, 0.05), seen)
    blind = TapeMemory(0.5)
    assert np.array_equal(blind.behind(0.5, seen, 0.05), seen)
    assert len(blind.recall(0.5)[0]) == 0


def test_bad_odometry_is_no_motion() -> None:
    odom = DeadReckoning()
    for t, v, w in [(0.0, math.nan, 0.0), (0.02, 0.5, math.inf), (0.04, 1e300, 0.0),
                    (math.nan, 0.5, 0.0)]:
        odom.add(t, v, w)
    assert odom.pose_at(0.1) is None
    for k in range(11):
        odom.add(0.1 * k, 0.5, 0.0)
    assert odom.pose_at(0.5) is not None
    odom.add(0.2, 3.0, 0.0)                  # older than the pose already integrated: ignored
    assert math.isclose(odom.pose_at(1.0)[0], 0.5, abs_tol=1e-12)


def test_a_tilted_mount_without_odometry_says_so_after_a_second() -> None:
    from visionpf_ros.core.geometry.mount import CameraExtrinsics
    from visionpf_ros.core.vision.detector import FloorMount, LineDetector

    mount = FloorMount(CameraExtrinsics(0.1, 0.0, 0.15, 0.0, math.radians(40.0), 0.0), 1.0,
                       memory=0.5)
    detector = LineDetector(mount=mount)
    assert detector.odometry_problem(10.0) == ""          # the first frame: not yet
    assert detector.odometry_problem(10.5) == ""
    assert "no odometry yet" in detector.odometry_problem(11.5)
    detector.on_odometry(11.5, 0.2, 0.0)
    assert detector.odometry_problem(12.0) == ""
    assert "no odometry for 2.0 s" in detector.odometry_problem(13.5)
    assert LineDetector().odometry_problem(20.0) == ""     # the downward camera keeps none
