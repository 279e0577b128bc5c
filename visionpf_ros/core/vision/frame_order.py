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
Frame order: which camera frames a tracker may use, by their stamps.

ROS-free.

A tracker that keeps state from frame to frame (the line detector's direction of travel)
must not see a frame stamped before one it already used: an earlier stamp looks like a new
stream, the tracking restarts, and the re-initialised direction can be the opposite one.
:class:`FrameOrder` lets a frame through when its stamp is not older than the last one's
(an equal stamp, a duplicate, passes) and drops older ones, except when the stream really
restarted:

- the receiver's clock went backwards too (a restarted simulator: sim time jumped back), or
- ``restart_after`` frames in a row were older than the last used one (the source's clock
  restarted on its own).

Then the caller resets the tracker and uses the frame.
"""
from __future__ import annotations

from enum import Enum


class Order(str, Enum):
    """What to do with a frame."""

    USE = "use"          # in order (or a duplicate stamp)
    DROP = "drop"        # older than the last used frame: skip it, keep the tracking state
    RESTART = "restart"  # a new stream: reset the tracking, then use the frame


class FrameOrder:
    """Stamp bookkeeping of the frames a tracker used."""

    def __init__(self, restart_after: int = 3) -> None:
        if restart_after < 1:
            raise ValueError(f"restart_after must be >= 1, got {restart_after}")
        self.restart_after = restart_after
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next frame is used."""
        self._stamp: float | None = None   # of the last used frame [s]
        self._now: float | None = None     # receiver's clock when it came [s]
        self._dropped = 0                  # older frames in a row since then

    @property
    def last_stamp(self) -> float | None:
        """Stamp [s] of the last frame used."""
        return self._stamp

    def check(self, stamp: float, now: float) -> Order:
        """Classify the frame stamped ``stamp`` [s] that arrived at ``now`` [s, receiver]."""
        if self._stamp is None or stamp >= self._stamp:
            order = Order.USE
        elif self._now is not None and now < self._now:
            order = Order.RESTART
        else:
            self._dropped += 1
            if self._dropped < self.restart_after:
                return Order.DROP
            order = Order.RESTART
        self._stamp, self._now, self._dropped = stamp, now, 0
        return order
