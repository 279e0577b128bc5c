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
Tell, ROS-free, when messages are stamped on another clock than the node's.

A controller on wall time (``use_sim_time`` false) beside the simulator sees odometry
stamped in sim seconds (a few seconds since its start) while its own clock reads about
1.8e9 s: every message counts as stale and the robot never moves. A stamp more than
``TOLERANCE`` away from the node's clock is not late or early data but another time base.
Stamps and now are seconds; a node's clock that reads 0 has not started (no /clock yet:
the gate names that case).
"""
from __future__ import annotations

import math

TOLERANCE = 3600.0   # [s] a stamp further than this from the node's clock: another clock
WALL_EPOCH = 1e9     # [s] a wall clock (seconds since 1970) reads more than this (2001 on)


def time_base_mismatch(what: str, stamp: float, now: float) -> str | None:
    """Return why ``what`` stamped ``stamp`` is on another clock than ``now`` (None: same)."""
    if not (math.isfinite(stamp) and math.isfinite(now)) or now == 0.0 \
            or abs(now - stamp) <= TOLERANCE:
        return None
    if stamp < WALL_EPOCH <= now:
        advice = ("set use_sim_time:=true (the messages carry sim time, e.g. the "
                  "simulator's /clock; this node runs on wall time)")
    elif now < WALL_EPOCH <= stamp:
        advice = ("set use_sim_time:=false (the messages carry wall time; this node runs on "
                  "sim time)")
    else:
        advice = ("set use_sim_time to what the publishers use (a bag replayed without "
                  "use_sim_time:=true and its /clock?)")
    return (f"stamps from another clock: {advice}; {what} stamped {stamp:.3f} s, the node's "
            f"clock reads {now:.3f} s: every message counts as stale")


class TimeBaseCheck:
    """The newest verdict per input; :meth:`check` returns a log line when a mismatch begins."""

    def __init__(self) -> None:
        self._problems: dict[str, str | None] = {}

    @property
    def problem(self) -> str | None:
        """Return the mismatch of an input whose newest message is on another clock, or None."""
        return next((p for p in self._problems.values() if p is not None), None)

    def check(self, what: str, stamp: float, now: float) -> str | None:
        """Judge one message of ``what``; return the line to log when a mismatch begins."""
        before = self.problem
        self._problems[what] = time_base_mismatch(what, stamp, now)
        after = self.problem
        return after if before is None and after is not None else None
