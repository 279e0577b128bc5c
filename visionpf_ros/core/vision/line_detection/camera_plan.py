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

"""Per-camera work (prepared when CameraInfo arrives) and the pixel mappings it serves."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...geometry.camera import CameraIntrinsics
from .numeric import catmull_rom, minus_point


def undistortion_table(intr: CameraIntrinsics, us: np.ndarray, vs: np.ndarray,
                       step: int = 16) -> np.ndarray:
    """
    Undistorted pixel coordinates of the pixel grid us x vs (len(vs) x len(us) x 2, float32).

    Exact (cv2.undistortPoints) on a grid every ``step`` px, bicubic in between: the lens map is
    smooth, and 0.1 M exact points would cost seconds at 1280x720.
    """
    gu = np.arange(-step, intr.width + 3 * step, step, dtype=np.float64)
    gv = np.arange(-step, intr.height + 3 * step, step, dtype=np.float64)
    uu, vv = np.meshgrid(gu, gv)
    n = intr.pixels_to_normalized(np.column_stack((uu.ravel(), vv.ravel())))
    disp = np.stack((intr.fx * n[:, 0] + intr.cx - uu.ravel(),
                     intr.fy * n[:, 1] + intr.cy - vv.ravel()),
                    axis=-1).reshape(len(gv), len(gu), 2)
    fu = (us + step) / step
    iu = np.floor(fu).astype(np.int64)
    fv = (vs + step) / step
    iv = np.floor(fv).astype(np.int64)
    rows = catmull_rom(np.stack([disp[:, iu + k - 1, :] for k in range(4)], axis=-1),
                       (fu - iu)[None, :, None])
    table = catmull_rom(np.stack([rows[iv + k - 1] for k in range(4)], axis=-1),
                        (fv - iv)[:, None, None])
    return (table + np.stack(np.meshgrid(us, vs), axis=-1)).astype(np.float32)


@dataclass
class CameraPlan:
    """Per-camera (and per-configuration) work, prepared when the CameraInfo arrives."""

    key: tuple
    width_px: float                    # expected tape width [full-resolution px]
    scale: int                         # processing pixel = scale full-resolution pixels
    levels: int
    kernel: np.ndarray                 # background flattening square
    min_length_px: float
    roi: tuple[int, int, int, int]     # x0, y0, x1, y1
    lut: np.ndarray | None             # processing pixel (row, col) -> undistorted full-res px
    ideal: CameraIntrinsics
    roi_corners: np.ndarray            # the ROI's 4 corners, undistorted full-res px


def undistorted_pixels(intr: CameraIntrinsics, uv: np.ndarray) -> np.ndarray:
    """Map the (distorted) pixels ``uv`` (N x 2) into the undistorted image lines are fitted in."""
    if not intr.has_distortion:
        return uv
    n = intr.pixels_to_normalized(uv)
    return np.column_stack((n[:, 0] * intr.fx + intr.cx, n[:, 1] * intr.fy + intr.cy))


def to_undistorted(nz: np.ndarray, flat: np.ndarray, plan: CameraPlan) -> np.ndarray:
    """
    Processing-resolution pixels -> undistorted full-resolution pixel coordinates.

    ``nz``: their (x, y) indices (N x 2), ``flat``: their flat indices in the image.
    cv2.pyrDown centres output pixel i on input pixel 2i, hence u = i * scale exactly.
    """
    if plan.lut is None:
        pts = nz.astype(np.float64)   # integers: the float arithmetic below is exact
        pts *= plan.scale
        return minus_point(pts, (-plan.roi[0], -plan.roi[1]))   # + the ROI's corner
    return plan.lut.reshape(-1, 2).take(flat, axis=0).astype(np.float64)


def to_distorted(ideal_px: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
    """Map undistorted full-resolution pixels back into the (distorted) image."""
    if not intr.has_distortion:
        return ideal_px
    n = np.column_stack(((ideal_px[:, 0] - intr.cx) / intr.fx,
                         (ideal_px[:, 1] - intr.cy) / intr.fy))
    return intr.normalized_to_pixels(n)
