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
The robot's error to the tape it follows: ``/sim/ground_truth/path_error`` (no rclpy).

Which tape, and where on it, is decided by continuity, not by the nearest point alone: at the
start the nearest tape point whose tangent is best aligned with the robot (a robot at a
crossing follows the branch it heads along); then, on a curved path, the nearest point within
``WINDOW`` of arc length of the previous one, so that a crossing, or a part of the track that
comes close, never takes the ground truth to the other branch. Past an open end (or before the
start) the cross-track distance means nothing: it is NaN with the flag ``past_end`` (or
``before_start``) and s runs on past the end (below 0 before the start). There, another tape
within ``JOIN_DISTANCE`` and heading within 60 deg of the robot's yaw (a T-junction, a track
made of several tapes) becomes the followed tape.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

from visionpf_ros.core.geometry.camera import GroundLine, wrap_angle
from visionpf_ros.core.geometry.path import Path, PathPoint

WINDOW = 0.5          # [m] of arc length either side of the previous nearest point
ALIGN_TOLERANCE = 0.02  # [m] nearest points this close in distance are told apart by heading
JOIN_DISTANCE = 0.15  # [m] past an end: another tape this near (and aligned) takes over
ON_TAPE, PAST_END, BEFORE_START = "", "past_end", "before_start"


@dataclass(frozen=True)
class PathError:
    """Cross-track [m] (NaN off the tape's ends), heading error [rad], s [m] and a flag."""

    distance: float
    heading: float
    s: float
    flag: str = ON_TAPE  # "", "past_end" or "before_start"
    tape: int = 0        # index of the followed tape in the world

    def as_tuple(self) -> tuple[float, float, float]:
        return self.distance, self.heading, self.s


class PathTracker:
    """Follow the robot along its tape (see the module docstring)."""

    def __init__(self, tapes: Sequence[tuple[Optional[GroundLine], Optional[Path]]]) -> None:
        if not tapes:
            raise ValueError("PathTracker: no tape")
        self.tapes = list(tapes)
        self.tape: Optional[int] = None
        self.s = 0.0

    def error(self, x: float, y: float, yaw: float) -> PathError:
        """Return the error of the robot's centre at (x, y, yaw) and remember its place."""
        if self.tape is None:
            self.tape, point = self._best_start(x, y, yaw)
        else:
            point = self._continue(x, y)
        line, path = self.tapes[self.tape]
        if path is None:
            s = math.cos(line.heading) * (x - line.x0) + math.sin(line.heading) * (y - line.y0)
            return PathError(line.signed_distance(x, y), wrap_angle(line.heading - yaw), s,
                             ON_TAPE, self.tape)
        if point.beyond_end > 0.0:
            joined = self._join(x, y, yaw)
            if joined is not None:
                self.tape, point = joined
                path = self.tapes[self.tape][1]
        self.s = point.s
        if point.beyond_end > 0.0 and path is not None:
            past = point.s >= 0.5 * path.length
            return PathError(math.nan, math.nan,
                             point.s + point.beyond_end if past else point.s - point.beyond_end,
                             PAST_END if past else BEFORE_START, self.tape)
        return PathError(point.distance, wrap_angle(point.heading - yaw), point.s, ON_TAPE,
                         self.tape)

    def _best_start(self, x: float, y: float, yaw: float) -> tuple[int, Optional[PathPoint]]:
        best = None
        for i, (line, path) in enumerate(self.tapes):
            if path is None:
                d, align, point = abs(line.signed_distance(x, y)), math.cos(line.heading - yaw), \
                    None
            else:
                point = path.nearest_aligned(x, y, yaw, ALIGN_TOLERANCE)
                d, align = abs(point.distance), math.cos(point.heading - yaw)
            key = (round(d / ALIGN_TOLERANCE), -align)
            if best is None or key < best[0]:
                best = (key, i, point)
        return best[1], best[2]

    def _continue(self, x: float, y: float) -> Optional[PathPoint]:
        path = self.tapes[self.tape][1]
        if path is None:
            return None
        point = path.nearest(x, y)
        ds = point.s - self.s
        if path.closed:
            ds = (ds + 0.5 * path.length) % path.length - 0.5 * path.length
        if abs(ds) <= WINDOW:
            return point
        return path.nearest_in(x, y, self.s - WINDOW, self.s + WINDOW)

    def _join(self, x: float, y: float, yaw: float) -> Optional[tuple[int, PathPoint]]:
        for i, (line, path) in enumerate(self.tapes):
            if i == self.tape or path is None:
                continue
            point = path.nearest_aligned(x, y, yaw, ALIGN_TOLERANCE)
            if (abs(point.distance) <= JOIN_DISTANCE and point.beyond_end == 0.0
                    and math.cos(point.heading - yaw) > 0.5):
                return i, point
        return None
