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
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) >= 2:
        pts = pts[np.concatenate(([True], np.any(np.diff(pts, axis=0) != 0.0, axis=1)))]
    if len(pts) < 2:
        return EMPTY_PATH
    forward = np.array([math.cos(curve.theta), math.sin(curve.theta)])
    ref = np.asarray(curve.reference_m, float)
    near = int(np.argmin(np.hypot(*(pts - ref).T)))
    local = pts[min(near + 1, len(pts) - 1)] - pts[max(near - 1, 0)]
    if float(local @ forward) < 0.0:  # the points run against the direction of travel
        pts = pts[::-1]
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    yaw = np.unwrap(np.arctan2(np.gradient(pts[:, 1], s), np.gradient(pts[:, 0], s)))
    s_ref = _arc_length_nearest(pts, s, ref)
    if s_ref <= 0.0:  # before the first point: back along its tangent
        t0 = np.array([math.cos(yaw[0]), math.sin(yaw[0])])
        start = np.array([*(pts[0] + s_ref * t0), yaw[0]])
    else:
        start = np.array([np.interp(s_ref, s, pts[:, 0]), np.interp(s_ref, s, pts[:, 1]),
                          np.interp(s_ref, s, yaw)])
    ahead = s > s_ref + 1e-9
    poses = np.vstack((start, np.column_stack((pts[ahead], yaw[ahead]))))
    rot, origin = frame
    base = poses[:, :2] @ rot.T + origin
    return np.column_stack((base, poses[:, 2] + math.atan2(rot[1, 0], rot[0, 0])))


def _arc_length_nearest(pts: np.ndarray, s: np.ndarray, p: np.ndarray) -> float:
    """Return the arc length of the polyline's point nearest ``p`` (< 0: before its start)."""
    seg = np.diff(pts, axis=0)
    length2 = np.sum(seg * seg, axis=1)
    t = np.sum((p - pts[:-1]) * seg, axis=1) / length2
    t[1:] = np.maximum(t[1:], 0.0)      # only the first segment extends backwards,
    t[:-1] = np.minimum(t[:-1], 1.0)    # only the last one forwards
    foot = pts[:-1] + t[:, None] * seg
    i = int(np.argmin(np.hypot(*(foot - p).T)))
    return float(s[i] + t[i] * math.sqrt(length2[i]))


def detected_path(detector: LineDetector, believed: CameraExtrinsics) -> np.ndarray:
    """Return the path of the detector's last line (:func:`tape_path`), empty when none."""
    tape, curve = detector.last_tape, detector.last_curve
    if tape is None or curve is None:
        return EMPTY_PATH
    return tape_path(tape, curve, floor_frame(detector.mount, believed))
