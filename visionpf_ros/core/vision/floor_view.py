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
Ground plane first: any camera (downward or tilted, distorted or not) -> a metric floor view.

:func:`plan_floor` does the per-camera work once (when CameraInfo or the mount changes): the
floor frame of the features, the view's scale and extent and the ``cv2.remap`` tables;
:meth:`FloorPlan.view` then costs one remap per frame (none for the downward undistorted
camera, whose view is the image itself). docs/line_detector.md, "Ground plane first".

The floor frame is the one the features are given in: for the *features camera* at height h
over the frame's origin, a floor point (x, y) is the image-plane point gamma (x, y),
gamma = 1 / h. ``ground_projection`` on: ``base_link`` and the virtual downward camera
(gamma = 1 / virtual_camera_height); off: the physical camera's own floor frame (x along
image up, y along image left, origin under the optical centre, gamma = 1 / camera_height).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from ..geometry.camera import CameraIntrinsics
from ..geometry.mount import CameraExtrinsics, GroundProjection
from .detector_hints import view_too_small
from .tape import FloorView

# Far floor whose pixels are coarser than this fraction of the tape cannot show it (the tape
# finder needs about 3 px across it): left out of the view.
MIN_PX_ACROSS_TAPE = 3.0
# The tape is found when the view is at least this many tape widths across (floor each side)
# and this many along the direction of travel (a forward camera's depth of floor): measured on
# cameras 0.10-0.15 m high pitched 40-55 deg down, tapes 15-70 mm, the tape was found at 3.7
# widths along and more, missed at 3.5 and less (docs/camera_mount.md, "A low, steep camera").
MIN_WIDTHS_ACROSS = 3.0
MIN_WIDTHS_ALONG = 3.7
# A remapped view has at most this fraction of the image's pixels: the remap and the search
# cost a bounded share of the frame time, whatever the mount.
VIEW_PIXEL_BUDGET = 0.5


@dataclass(frozen=True)
class FloorPlan:
    """One camera's floor view: scale, extent, remap tables (None: the image is the view)."""

    intrinsics: CameraIntrinsics
    metres_per_px: float
    origin_m: tuple[float, float]
    shape: tuple[int, int]                     # view rows, cols
    maps: tuple[np.ndarray, np.ndarray] | None
    valid: np.ndarray                          # view pixels that see the floor
    gamma: float                               # of the features camera [1/m]
    across_m: float                            # floor width seen at mid depth [m]
    depth_m: tuple[float, float]               # nearest and farthest floor x in view [m]
    crop: tuple[int, int, int, int] | None = None  # identity view: image columns/rows kept

    @property
    def is_identity(self) -> bool:
        """Tell whether the view is the image itself (downward, undistorted, square pixels)."""
        return self.maps is None

    def view(self, image: np.ndarray) -> FloorView:
        """Return the frame seen as the floor: one remap, or the image itself or a crop of it."""
        if self.maps is not None:
            image = cv2.remap(image, self.maps[0], self.maps[1], cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REPLICATE)
        elif self.crop is not None:
            x0, y0, x1, y1 = self.crop
            image = image[y0:y1, x0:x1]
        return FloorView(image, self.valid, self.metres_per_px, self.origin_m)

    def with_roi(self, roi: tuple[int, int, int, int]) -> "FloorPlan":
        """Return the plan restricted to the camera pixels (x0, y0, x1, y1) (x1, y1 exclusive)."""
        x0, y0, x1, y1 = roi
        intr = self.intrinsics
        if (x0, y0, x1, y1) == (0, 0, intr.width, intr.height):
            return self
        if self.maps is None:  # the image is the view: crop it, shift the origin
            ox, oy = self.origin_m
            mpx = self.metres_per_px
            return replace(self, crop=roi, valid=self.valid[y0:y1, x0:x1],
                           origin_m=(ox - y0 * mpx, oy - x0 * mpx), shape=(y1 - y0, x1 - x0))
        map_x, map_y = cv2.convertMaps(self.maps[0], self.maps[1], cv2.CV_32FC1)
        valid = self.valid & (map_x >= x0) & (map_x < x1) & (map_y >= y0) & (map_y < y1)
        rows, cols = np.flatnonzero(valid.any(axis=1)), np.flatnonzero(valid.any(axis=0))
        if rows.size == 0:
            return replace(self, valid=valid)
        # the view cut to the ROI's floor (the finder searches the whole view), origin shifted
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        ox, oy = self.origin_m
        mpx = self.metres_per_px
        maps = tuple(np.ascontiguousarray(m[r0:r1, c0:c1]) for m in self.maps)
        return replace(self, maps=maps,
                       valid=valid[r0:r1, c0:c1], shape=(r1 - r0, c1 - c0),
                       origin_m=(ox - r0 * mpx, oy - c0 * mpx))

    def tape_problem(self, tape_width_m: float) -> str:
        """Return why this view cannot hold a tape this wide ('' if it can)."""
        near, far = self.depth_m
        along = far - near
        widest = min(self.across_m / MIN_WIDTHS_ACROSS, along / MIN_WIDTHS_ALONG)
        if tape_width_m <= widest:
            return ""
        # the floor in view scales with the camera's height at a given pitch
        return view_too_small(tape_width_m, self.across_m, along, self.depth_m, widest,
                              tape_width_m / widest, MIN_WIDTHS_ACROSS, MIN_WIDTHS_ALONG)


def camera_floor_frame(extrinsics: CameraExtrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Return the physical camera's floor frame in ``base_link``: (rotation 2x2, origin)."""
    c, s = math.cos(extrinsics.yaw), math.sin(extrinsics.yaw)
    return np.array([[c, -s], [s, c]]), np.array([extrinsics.x, extrinsics.y])


def plan_floor(intrinsics: CameraIntrinsics, extrinsics: CameraExtrinsics,
               virtual_height: float | None, tape_width_m: float,
               max_lookahead: float = 0.0) -> FloorPlan:
    """
    Plan the floor view of one camera on one mount (ValueError when it sees no floor).

    ``virtual_height`` None: features of the physical camera, taken as looking straight down
    (its own floor frame); else of the virtual camera over ``base_link`` at that height.
    The scale is the floor size of a pixel at the optical axis (finer floor is not kept);
    the extent is the floor in view whose pixels are finer than the tape over
    ``MIN_PX_ACROSS_TAPE`` (and nearer than ``max_lookahead`` when > 0), with the scale
    coarsened until the view has at most ``VIEW_PIXEL_BUDGET`` of the image's pixels.
    """
    proj = GroundProjection(extrinsics, intrinsics)
    if virtual_height is None:
        rot, origin = camera_floor_frame(extrinsics)
        gamma = 1.0 / extrinsics.z
    else:
        rot, origin = np.eye(2), np.zeros(2)
        gamma = 1.0 / virtual_height
    if extrinsics.optical_axis[2] >= 0.0:
        raise ValueError(f"camera_pitch {extrinsics.pitch:.3f} rad (roll {extrinsics.roll:.3f})"
                         " looks up or level: the optical axis must point at the floor")
    w, h = intrinsics.width, intrinsics.height
    if (extrinsics.is_downward and not intrinsics.has_distortion
            and intrinsics.fx == intrinsics.fy and virtual_height is None):
        return _identity_plan(intrinsics, extrinsics, gamma)

    def to_frame(xy_base: np.ndarray) -> np.ndarray:
        return (xy_base - origin) @ rot  # rot^T (p - o), row vectors

    # the floor under a grid of pixels: scale and extent
    step = max(1, min(w, h) // 60)
    u, v = np.meshgrid(np.arange(0, w, step, dtype=float), np.arange(0, h, step, dtype=float))
    uv = np.column_stack((u.ravel(), v.ravel()))
    ground, hits = proj.pixels_to_ground(uv)
    right, hits_r = proj.pixels_to_ground(uv + [1.0, 0.0])
    down, hits_d = proj.pixels_to_ground(uv + [0.0, 1.0])
    hits = hits & hits_r & hits_d
    if not np.any(hits):
        raise ValueError("the camera mount sees no floor below the horizon")
    du, dv = right - ground, down - ground
    footprint = np.sqrt(np.abs(du[:, 0] * dv[:, 1] - du[:, 1] * dv[:, 0]))  # [m per px]
    centre, centre_hit = proj.pixels_to_ground(
        np.array([[intrinsics.cx, intrinsics.cy], [intrinsics.cx + 1.0, intrinsics.cy],
                  [intrinsics.cx, intrinsics.cy + 1.0]]))
    if np.all(centre_hit):
        a, b = centre[1] - centre[0], centre[2] - centre[0]
        mpx = math.sqrt(abs(a[0] * b[1] - a[1] * b[0]))
    else:
        mpx = float(np.min(footprint[hits]))
    keep = hits & (footprint <= tape_width_m / MIN_PX_ACROSS_TAPE)
    if max_lookahead > 0.0:
        keep &= ground[:, 0] <= max_lookahead
    if not np.any(keep):
        keep = hits & (footprint <= np.min(footprint[hits]) * 1.0001)
    pts = to_frame(ground[keep])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mpx = max(mpx, math.sqrt((hi[0] - lo[0]) * (hi[1] - lo[1]) / (VIEW_PIXEL_BUDGET * w * h)))
    rows = max(2, int(math.ceil((hi[0] - lo[0]) / mpx)) + 1)
    cols = max(2, int(math.ceil((hi[1] - lo[1]) / mpx)) + 1)
    origin_m = (float(hi[0]), float(hi[1]))
    view = FloorView(np.zeros((1, 1), np.uint8), np.zeros((1, 1), bool), mpx, origin_m)
    cu, cv_ = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    floor = view.to_floor(np.column_stack((cu.ravel(), cv_.ravel())))
    base = floor @ rot.T + origin
    n, front = proj.ground_to_normalized_points(base)
    pix = np.full_like(n, -1.0)
    pix[front] = intrinsics.normalized_to_pixels(n[front])
    inside = front & (pix[:, 0] >= 0) & (pix[:, 0] <= w - 1) & (pix[:, 1] >= 0) & \
        (pix[:, 1] <= h - 1)
    if max_lookahead > 0.0:
        inside &= base[:, 0] <= max_lookahead
    map_x = pix[:, 0].reshape(rows, cols).astype(np.float32)
    map_y = pix[:, 1].reshape(rows, cols).astype(np.float32)
    maps = cv2.convertMaps(map_x, map_y, cv2.CV_16SC2)
    valid = inside.reshape(rows, cols)
    vis = floor[inside]
    return FloorPlan(intrinsics, mpx, origin_m, (rows, cols), maps, valid, gamma,
                     _across_at_mid_depth(vis, mpx), (float(vis[:, 0].min()),
                                                      float(vis[:, 0].max())))


def _identity_plan(intr: CameraIntrinsics, extrinsics: CameraExtrinsics,
                   gamma: float) -> FloorPlan:
    mpx = extrinsics.z / intr.fx
    origin = (intr.cy * mpx, intr.cx * mpx)
    valid = np.ones((intr.height, intr.width), bool)
    half_depth = 0.5 * intr.height * mpx
    return FloorPlan(intr, mpx, origin, (intr.height, intr.width), None, valid, gamma,
                     intr.width * mpx, (-half_depth, half_depth))


def _across_at_mid_depth(floor: np.ndarray, mpx: float) -> float:
    """Return the floor width [m] the view sees at its middle depth (x)."""
    mid = 0.5 * (floor[:, 0].min() + floor[:, 0].max())
    band = np.abs(floor[:, 0] - mid) <= mpx
    ys = floor[band, 1]
    return float(ys.max() - ys.min() + mpx) if len(ys) else 0.0
