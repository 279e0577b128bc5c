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
The tape a forward camera saw in earlier frames, carried under the robot by odometry.

A forward camera does not see the floor under base_link, where the virtual camera's features
are read (docs/camera_mount.md, section 2). The tape there was in view a moment before: this
module keeps the centre points of earlier frames in a frame fixed to the floor (dead reckoning
of the odometry's twist), and gives them back in the current base_link, behind the tape in
view. The features are then fitted on tape that was seen at the reference point, not on a
circle extrapolated from the near edge of the view (which tilts on a bend's entry).

Deterministic given the odometry: a twist sample holds from its stamp on (zero-order hold),
so a frame at t uses only the samples stamped before t, whatever their arrival order after.
"""
from __future__ import annotations

import math
import numpy as np

__all__ = ["DeadReckoning", "TapeMemory"]

MAX_GAP_S = 0.5          # no odometry for this long: the motion is unknown, forget the tape
MAX_SPEED = 20.0         # [m/s], and [rad/s] of yaw rate: beyond, a twist is no floor robot's
JOIN_WIDTHS = 1.0        # remembered tape this far off the tape in view (widths): forget it
# the view's nearest tape (widths): its cross-sections are cut by the view's edge, so its centre
# points are the finder's extrapolation; remembered tape, measured mid-view, replaces it
NEAR_EDGE_WIDTHS = 2.0


def _advance(pose: np.ndarray, v: float, w: float, dt: float) -> np.ndarray:
    """Return the pose after ``dt`` at constant (v, w): the exact arc, not an Euler step."""
    x, y, yaw = pose
    half = 0.5 * w * dt
    chord = v * dt * (math.sin(half) / half if abs(half) > 1e-9 else 1.0)
    return np.array([x + chord * math.cos(yaw + half), y + chord * math.sin(yaw + half),
                     yaw + w * dt])


class DeadReckoning:
    """The pose in a floor-fixed frame from twist samples (v, w), each held from its stamp."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the motion: the next sample starts a new floor frame."""
        self._t: float | None = None         # the stamp the pose is integrated to
        self._pose = np.zeros(3)
        self._twist: tuple[float, float, float] | None = None   # (stamp, v, w) in effect
        self._pending: list[tuple[float, float, float]] = []

    @property
    def last_stamp(self) -> float | None:
        """Return the newest sample's stamp (None: none yet)."""
        stamps = [t for t, _, _ in self._pending] + ([self._twist[0]] if self._twist else [])
        return max(stamps) if stamps else None

    def add(self, stamp: float, v: float, w: float) -> None:
        """Take one odometry sample (forward speed [m/s], yaw rate [rad/s])."""
        if not (math.isfinite(stamp) and abs(v) <= MAX_SPEED and abs(w) <= MAX_SPEED):
            return                           # NaN, inf or implausible: not a motion
        if self._t is not None and stamp < self._t:
            return                           # before the pose already integrated: too late
        self._pending.append((stamp, float(v), float(w)))

    def pose_at(self, stamp: float) -> np.ndarray | None:
        """Return (x, y, yaw) at ``stamp``; None when the motion up to it is unknown."""
        self._pending.sort()
        if self._t is None:
            if not self._pending or self._pending[0][0] > stamp:
                return None
            self._twist = self._pending.pop(0)
            self._t = self._twist[0]
        if stamp < self._t:
            return None                      # a frame older than the integrated pose
        while self._pending and self._pending[0][0] < stamp:
            nxt = self._pending.pop(0)
            self._step(nxt[0])
            self._twist = nxt
        self._step(stamp)
        return None if stamp - self._twist[0] > MAX_GAP_S else self._pose.copy()

    def _step(self, until: float) -> None:
        _, v, w = self._twist
        self._pose = _advance(self._pose, v, w, until - self._t)
        self._t = until


class TapeMemory:
    """Centre points of earlier frames, up to ``length`` metres of tape behind the view."""

    def __init__(self, length: float) -> None:
        self.length = float(length)
        self.odometry = DeadReckoning()
        self._seen: np.ndarray | None = None   # (N, 2) in the floor-fixed frame, along travel
        self._end: float | None = None          # the tape's end seen this far past the last point

    def reset(self) -> None:
        """Forget the tape and the motion (a restart, a new mount)."""
        self.odometry.reset()
        self.forget()

    def forget(self) -> None:
        """Forget the tape, keep the motion (the tape lost, or remembered tape disagreeing)."""
        self._seen = None

    def behind(self, stamp: float | None, points: np.ndarray, width_m: float,
               end_beyond: float | None = None) -> np.ndarray:
        """
        Return ``points`` (base_link, along travel) with the remembered tape before them.

        Only tape that joins the tape in view within ``JOIN_WIDTHS`` widths is used, and it
        replaces the view's first ``NEAR_EDGE_WIDTHS`` widths; then the result is remembered in
        turn, with where the tape ends (``end_beyond`` past the last point; None: not in view).
        Without odometry: ``points`` unchanged.
        """
        pts = np.asarray(points, float).reshape(-1, 2)
        pose = None if stamp is None or self.length <= 0.0 else self.odometry.pose_at(stamp)
        if pose is None or len(pts) < 2:
            self.forget()
            return pts
        s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
        inner = pts[min(int(np.searchsorted(s, NEAR_EDGE_WIDTHS * width_m)), len(pts) - 2):]
        before = self._before(pose, inner, width_m)
        merged = np.vstack([before, inner]) if len(before) else pts
        self._seen, self._end = _to_floor(pose, merged), end_beyond
        return merged

    def recall(self, stamp: float | None) -> tuple[np.ndarray, float | None]:
        """
        Return the remembered tape in base_link at ``stamp`` (along travel; empty: none).

        And where it ends past its last point (None: it went on out of view).
        """
        pose = None if stamp is None or self._seen is None else self.odometry.pose_at(stamp)
        if pose is None:
            self.forget()
            return np.empty((0, 2)), None
        return _to_base(pose, self._seen), self._end

    def _before(self, pose: np.ndarray, pts: np.ndarray, width_m: float) -> np.ndarray:
        if self._seen is None:
            return np.empty((0, 2))
        old = _to_base(pose, self._seen)
        start, tangent = pts[0], pts[1] - pts[0]
        tangent = tangent / max(math.hypot(*tangent), 1e-12)
        along = (old - start) @ tangent
        behind_view = np.flatnonzero(along < -1e-6)
        if not len(behind_view):
            return np.empty((0, 2))
        # the remembered piece ends at its point just behind the view's first one
        last = int(behind_view[np.argmax(along[behind_view])])
        gap = old[last] - start
        if abs(float(tangent[0] * gap[1] - tangent[1] * gap[0])) > JOIN_WIDTHS * width_m:
            self.forget()                    # odometry and view disagree (slip, a new tape)
            return np.empty((0, 2))
        old = old[:last + 1]
        # at most `length` of tape behind the view's first point
        gaps = np.hypot(*np.diff(np.vstack([old, start]), axis=0).T)
        behind = np.cumsum(gaps[::-1])[::-1]
        return old[behind <= self.length]


def _to_floor(pose: np.ndarray, pts: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pts @ np.array([[c, s], [-s, c]]) + pose[:2]


def _to_base(pose: np.ndarray, pts: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (pts - pose[:2]) @ np.array([[c, -s], [s, c]])
