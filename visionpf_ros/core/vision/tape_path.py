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
The visible tape as a path in ``base_link``: (x, y, yaw) from the reference point onwards.

What ``/tape_path`` (nav_msgs/Path) carries: the centre line the floor pipeline found, ordered
along the direction of travel, from the reference point of the features (``centreline``: the
point nearest the features camera's axis, extrapolated along the fit for a forward camera) to
the far end of what is seen; yaw is the tangent's direction. ROS-free.

The centre points are in the floor frame of the features (``floor_view``): ``base_link`` for
the virtual camera of a tilted mount, the physical camera's own floor frame otherwise (its
optical centre's foot and yaw in ``base_link``: ``floor_view.camera_floor_frame`` of the
believed mount, whose d, phi, beta the downward detector does not use itself).
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry.mount import CameraExtrinsics
from .centreline import CurveFeatures
from .floor_view import camera_floor_frame
from .detector import FloorMount, LineDetector
from .tape import TapeCurve

EMPTY_PATH = np.zeros((0, 3))


def floor_frame(mount: FloorMount, believed: CameraExtrinsics
                ) -> tuple[np.ndarray, np.ndarray]:
    """Return the features' floor frame in ``base_link`` (rotation 2 x 2, origin [m])."""
    if mount.virtual_height is not None:
        return np.eye(2), np.zeros(2)
    return camera_floor_frame(mount.extrinsics or believed)


def tape_path(tape: TapeCurve, curve: CurveFeatures,
              frame: tuple[np.ndarray, np.ndarray] = (np.eye(2), np.zeros(2))) -> np.ndarray:
    """
    Return the (N, 3) poses (x [m], y [m], yaw [rad]) of the tape ahead of the reference point.

    ``curve``: the tape's features (its tangent at the reference point gives the direction of
    travel, the order of ``tape.points_m`` does not); ``frame``: the floor frame in
    ``base_link`` (:func:`floor_frame`). The path starts at the centre line's point nearest
    the reference point (on the tape: the features' straight fit of a bending tape can lie
    beside it), or, for a reference point before the first point seen (a forward camera), at
    the reference point's distance back along the first point's tangent. The poses are the
    centre points beyond it; yaw is the tangent (central differences), unwrapped.
    """
    pts = np.asarray(tape.points_m, float).reshape(-1, 2)
    finite = np.isfinite(pts)
    if not finite.all():
        pts = pts[finite[:, 0] & finite[:, 1]]
    if len(pts) >= 2:
        moved = pts[1:] != pts[:-1]
        moved = moved[:, 0] | moved[:, 1]
        if not moved.all():  # repeated points out
            pts = pts[np.concatenate(([True], moved))]
    if len(pts) < 2:
        return EMPTY_PATH
    forward = np.array([math.cos(curve.theta), math.sin(curve.theta)])
    ref = np.asarray(curve.reference_m, float)
    off = pts - ref
    near = int(np.argmin(np.hypot(off[:, 0], off[:, 1])))
    local = pts[min(near + 1, len(pts) - 1)] - pts[max(near - 1, 0)]
    if float(local @ forward) < 0.0:  # the points run against the direction of travel
        pts = pts[::-1]
    seg = pts[1:] - pts[:-1]
    s = np.zeros(len(pts))
    np.cumsum(np.hypot(seg[:, 0], seg[:, 1]), out=s[1:])
    gradient = _gradient(pts, s)
    yaw = _unwrap(np.arctan2(gradient[:, 1], gradient[:, 0]))
    s_ref = _arc_length_nearest(pts, seg, s, ref)
    if s_ref <= 0.0:  # before the first point: back along its tangent
        t0 = np.array([math.cos(yaw[0]), math.sin(yaw[0])])
        start = np.array([*(pts[0] + s_ref * t0), yaw[0]])
    else:
        start = np.array([np.interp(s_ref, s, pts[:, 0]), np.interp(s_ref, s, pts[:, 1]),
                          np.interp(s_ref, s, yaw)])
    ahead = s > s_ref + 1e-9
    poses = np.empty((1 + int(np.count_nonzero(ahead)), 3))
    poses[0] = start
    poses[1:, :2] = pts[ahead]
    poses[1:, 2] = yaw[ahead]
    rot, origin = frame
    out = np.empty_like(poses)
    out[:, :2] = poses[:, :2] @ rot.T + origin
    out[:, 2] = poses[:, 2] + math.atan2(rot[1, 0], rot[0, 0])
    return out


def _gradient(f: np.ndarray, s: np.ndarray) -> np.ndarray:
    """
    Return ``np.gradient`` of each column of ``f`` (N >= 2) over the spacing ``s``.

    The same arithmetic in the same order, bit for bit, without its generic set-up (about
    half of this module's time per frame, for ~16 points).
    """
    dx = s[1:] - s[:-1]
    out = np.empty_like(f)
    if (dx == dx[0]).all():  # uniform: np.gradient's scalar spacing
        out[1:-1] = (f[2:] - f[:-2]) / (2.0 * dx[0])
    else:
        dx1, dx2 = dx[:-1, None], dx[1:, None]
        a = -dx2 / (dx1 * (dx1 + dx2))
        b = (dx2 - dx1) / (dx1 * dx2)
        c = dx1 / (dx2 * (dx1 + dx2))
        out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    out[0] = (f[1] - f[0]) / dx[0]
    out[-1] = (f[-1] - f[-2]) / dx[-1]
    return out


def _unwrap(p: np.ndarray) -> np.ndarray:
    """Return ``np.unwrap(p)`` of a 1-D float array, the same operations bit for bit."""
    dd = p[1:] - p[:-1]
    ddmod = np.mod(dd + math.pi, 2.0 * math.pi) - math.pi
    ddmod[(ddmod == -math.pi) & (dd > 0)] = math.pi
    correct = ddmod - dd
    correct[np.abs(dd) < math.pi] = 0.0
    up = p.copy()
    up[1:] = p[1:] + np.cumsum(correct)
    return up


def _arc_length_nearest(pts: np.ndarray, seg: np.ndarray, s: np.ndarray, p: np.ndarray
                        ) -> float:
    """Return the arc length of the polyline's point nearest ``p`` (< 0: before its start)."""
    length2 = seg[:, 0] * seg[:, 0] + seg[:, 1] * seg[:, 1]
    d = (p - pts[:-1]) * seg
    t = (d[:, 0] + d[:, 1]) / length2
    t[1:] = np.maximum(t[1:], 0.0)      # only the first segment extends backwards,
    t[:-1] = np.minimum(t[:-1], 1.0)    # only the last one forwards
    foot = pts[:-1] + t[:, None] * seg
    off = foot - p
    i = int(np.argmin(np.hypot(off[:, 0], off[:, 1])))
    return float(s[i] + t[i] * math.sqrt(length2[i]))


def detected_path(detector: LineDetector, believed: CameraExtrinsics) -> np.ndarray:
    """Return the path of the detector's last line (:func:`tape_path`), empty when none."""
    tape, curve = detector.last_tape, detector.last_curve
    if tape is None or curve is None:
        return EMPTY_PATH
    return tape_path(tape, curve, floor_frame(detector.mount, believed))
