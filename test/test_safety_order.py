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
Issue 14, item 5: one out-of-order image flipped the direction of travel.

An earlier stamp reset the detector's tracking; the next frame re-initialised within +-90 deg
of forward, so with the line's direction beyond 90 deg theta jumped by 180 deg and stayed
flipped. Now frames stamped before the last one used are dropped (tracking kept), duplicates
pass, and a real restart (the receiver's clock went back, or several older frames in a row)
resets the tracking. Core first, then the real node with rendered frames.
"""
from __future__ import annotations

import math

import pytest

from _detector_helpers import angle_error, pose_for_features, render
from test_detector_node import Rig, image_msg
from visionpf_ros.core.vision.frame_order import FrameOrder, Order


def test_frame_order_uses_in_order_and_duplicates_and_drops_older() -> None:
    order = FrameOrder(restart_after=3)
    assert [order.check(s, s) for s in (1.0, 1.1, 1.1, 1.2)] == [Order.USE] * 4
    assert order.check(1.05, 1.21) is Order.DROP and order.last_stamp == 1.2
    assert order.check(1.3, 1.31) is Order.USE
    # three older frames in a row: the source's clock restarted
    assert [order.check(0.1 * k, 1.4 + k) for k in (1, 2, 3)] == [Order.DROP, Order.DROP,
                                                                  Order.RESTART]
    assert order.last_stamp == pytest.approx(0.3)
    # the receiver's clock went back too (a restarted simulator): at once
    assert order.check(0.0, 0.0) is Order.RESTART


def test_frame_order_rejects_a_bad_setting() -> None:
    with pytest.raises(ValueError, match="restart_after must be >= 1, got 0"):
        FrameOrder(restart_after=0)


def frame(theta: float, stamp_ns: int):
    msg = image_msg(render(*pose_for_features(0.1, theta), "clean"), stamp=0)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return msg


def test_reordered_and_duplicated_frames_keep_the_direction(ros_module_context) -> None:
    rig = Rig(ros_module_context)
    try:
        ms = 1_000_000
        # the line's direction turns past 90 deg: continuity follows it
        thetas = [1.3, 1.45, 1.6, 1.75]
        for i, theta in enumerate(thetas):
            out = rig.send(frame(theta, 1000 * ms + 100 * ms * i))
            assert angle_error(out.point.y, theta) < 0.01, (i, out.point.y)
        n = len(rig.features)
        # an older frame (it would have reset the tracking): dropped, no output
        rig.send(frame(1.75, 1150 * ms), info=None, expect=False)
        assert len(rig.features) == n
        assert any("before the last one used (1.300 s): dropped, tracking kept" in w
                   for w in rig.warnings)
        # a duplicate stamp is used like any frame
        out = rig.send(frame(1.8, 1300 * ms), info=None)
        assert angle_error(out.point.y, 1.8) < 0.01
        # the next frame: still the same direction of travel, not 1.85 - pi
        out = rig.send(frame(1.85, 1400 * ms), info=None)
        assert angle_error(out.point.y, 1.85) < 0.01, out.point.y
        assert abs(out.point.y) > math.pi / 2
    finally:
        rig.close()
