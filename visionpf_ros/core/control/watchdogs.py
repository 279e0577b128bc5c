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
The controller's watchdogs, ROS-free.

- :class:`OdometryWatchdog`: the newest odometry is usable while at most
  ``odometry_timeout`` old;
- :class:`FeatureWatchdog`: the newest valid frame is usable while at most
  ``feature_timeout`` old; after a "no line" frame the line is lost rather than the
  detector silent;
- :class:`ClockWatchdog`: on a steady clock, the node's clock stands still when neither a
  control period nor a clock message came for ``clock_timeout``, seen on two checks in a
  row (one stall of the whole process is not enough).

Each has a ``timeout`` [s], replaced when the settings change. Stamps and now are seconds
of the node's clock; wall times seconds of a steady clock. Docs: docs/controller.md
("Safety and bad input", "Reliability").
"""
from __future__ import annotations

import math
from dataclasses import dataclass


def _age(stamp: float | None, now: float) -> float:
    return math.inf if stamp is None else now - stamp


class OdometryWatchdog:
    """Judge the age of the newest accepted odometry."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout

    def age(self, stamp: float | None, now: float) -> float:
        """Return now - ``stamp`` [s] (inf: no odometry yet)."""
        return _age(stamp, now)

    def stale(self, stamp: float | None, now: float) -> bool:
        """Tell whether odometry stamped ``stamp`` is too old (or missing) at ``now``."""
        return self.age(stamp, now) > self.timeout

    def why_unusable(self, stamp: float | None, now: float) -> str | None:
        """Return why the odometry cannot be used at ``now`` (None: it can)."""
        if stamp is None:
            return "no odometry yet"
        if now - stamp > self.timeout:
            return f"odometry older than {self.timeout} s"
        return None


class FeatureWatchdog:
    """Judge the age of the newest valid frame (the prediction's anchor)."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout

    def age(self, stamp: float | None, now: float) -> float:
        """Return now - ``stamp`` [s] (inf: no valid frame yet)."""
        return _age(stamp, now)

    def stale(self, stamp: float | None, line_lost: bool, now: float) -> bool:
        """Tell whether the detector fell silent: no valid frame for the timeout, line not lost."""
        return not line_lost and self.age(stamp, now) > self.timeout

    def why_unusable(self, stamp: float | None, line_lost: bool, now: float) -> str | None:
        """Return why the features cannot steer at ``now`` (None: they can)."""
        if stamp is None:
            return "no line in view" if line_lost else "no line features yet"
        if now - stamp > self.timeout:
            return (f"no line in view for {self.timeout} s" if line_lost
                    else f"line features older than {self.timeout} s")
        return None


@dataclass(frozen=True)
class ClockStandstill:
    """The node's clock stands still: publish zero torque on the steady clock."""

    silent: float  # [s] of wall time since the last sign of the clock
    first: bool    # the first check that found it standing still


class ClockWatchdog:
    """Tell, on a steady clock, when the node's clock stands still."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self._alive_wall: float | None = None   # last control period or clock message
        self._watch_start: float | None = None  # first check: time before it does not count
        self._suspect = False                   # the previous check found it silent
        self._lost = False

    @property
    def lost(self) -> bool:
        """Tell whether the clock counts as standing still (until :meth:`resume`)."""
        return self._lost

    def alive(self, wall: float) -> None:
        """Note a sign of the node's clock (a control period or a clock message) at ``wall``."""
        self._alive_wall = wall

    def check(self, wall: float) -> ClockStandstill | None:
        """Check at ``wall``: None while the clock runs, else how long it has stood still."""
        if self._watch_start is None:
            self._watch_start = wall
        alive = max(self._watch_start, self._alive_wall if self._alive_wall is not None
                    else -math.inf)
        silent = wall - alive
        if silent <= self.timeout:
            self._suspect = False
            return None
        if not self._suspect and not self._lost:
            self._suspect = True
            return None
        first, self._lost = not self._lost, True
        return ClockStandstill(silent, first)

    def resume(self) -> bool:
        """Note that a control period came; True if the clock had counted as standing still."""
        if not self._lost:
            return False
        self._lost = self._suspect = False
        return True
