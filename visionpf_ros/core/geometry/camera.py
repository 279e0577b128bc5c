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
Downward pin-hole camera: ground lines, image-plane features (rho, theta), pixels.

Conventions (docs/conventions.md has the derivation):

* World and body frames follow REP-103: x forward, y left, z up, yaw counter-clockwise.
* The camera looks straight down from height ``h``. Its *image plane* is taken at unit
  focal length, so ``gamma = f / h = 1 / h`` [1/m] and image-plane coordinates are
  normalised camera coordinates (dimensionless).
* Image-plane frame {Im}: axes parallel to the camera's mounting frame (forward, left),
  i.e. a top-down view. A ground point at (X, Y) [m] in the mounting frame is at
  ``p_im = gamma * (X, Y)``.
* The camera's optical frame (REP-103 ``*_optical``: x right, y down in the image,
  z along the optical axis, here pointing at the floor) relates to {Im} by
  ``x_n = -y_im``, ``y_n = -x_im`` for normalised optical coordinates (x_n, y_n).
* Features of a line with unit direction of travel ``t`` through point ``q`` (both in
  {Im}): ``theta = atan2(t_y, t_x)`` is the angle of the line's direction of travel
  measured from the camera's forward axis, and ``rho = n . q`` with the left normal
  ``n = (-sin theta, cos theta)``: rho > 0 when the line lies to the left.
  These are the paper's polar parameters in an image frame rotated by 90 degrees, the
  choice for which the interaction matrix is eq. 4's ``diag(gamma sin theta, -1)``.
* Camera mounting: optical centre at distance ``d`` and bearing ``phi`` from the robot's
  centre (body frame), camera frame yawed by ``beta`` from the body frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..validation import require_finite, require_positive


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class GroundLine:
    """A straight path on the floor: a point on it [m] and its heading of travel [rad]."""

    x0: float
    y0: float
    heading: float

    def __post_init__(self) -> None:
        require_finite(x0=self.x0, y0=self.y0, heading=self.heading)

    @classmethod
    def from_slope_intercept(cls, a: float, b: float, direction: int = 1) -> "GroundLine":
        """
        Return the paper's line ``y = a x + b``.

        Travelled towards increasing x (direction +1) or decreasing x (direction -1).
        """
        require_finite(a=a, b=b)
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {direction!r}")
        return cls(0.0, float(b), math.atan2(direction * a, direction))

    @property
    def direction(self) -> np.ndarray:
        return np.array([math.cos(self.heading), math.sin(self.heading)])

    @property
    def left_normal(self) -> np.ndarray:
        return np.array([-math.sin(self.heading), math.cos(self.heading)])

    def signed_distance(self, x: float, y: float) -> float:
        """
        Distance [m] from (x, y) to the line.

        Positive when the line lies to the left of the point (seen along the direction of
        travel).
        """
        n = self.left_normal
        return float(n[0] * (self.x0 - x) + n[1] * (self.y0 - y))


@dataclass(frozen=True)
class CameraMount:
    """
    Where the downward camera sits on the robot.

    height: h [m] above the floor; d [m] and phi [rad]: position of the optical centre
    in the body frame, (d cos phi, d sin phi); beta [rad]: yaw of the camera frame from
    the body frame.
    """

    height: float = 1.0
    d: float = 0.0
    phi: float = 0.0
    beta: float = 0.0

    def __post_init__(self) -> None:
        require_positive(height=self.height)
        require_finite(d=self.d, phi=self.phi, beta=self.beta)
        if self.d < 0.0:
            raise ValueError(f"d must be >= 0 (use phi for the bearing), got {self.d}")

    @property
    def gamma(self) -> float:
        """Return gamma = f / h with the image plane at unit focal length [1/m]."""
        return 1.0 / self.height

    @property
    def is_centred(self) -> bool:
        return self.d == 0.0 and self.beta == 0.0


def line_features(x: float, y: float, yaw: float, line: GroundLine,
                  mount: CameraMount = CameraMount()) -> tuple[float, float]:
    """
    Return the true image-plane features (rho, theta) of ``line`` for the pose (x, y, yaw).

    As seen by the camera on ``mount`` (projection of section 2.3.1, derived in docs).
    """
    require_finite(x=x, y=y, yaw=yaw)
    cam_x = x + mount.d * math.cos(yaw + mount.phi)
    cam_y = y + mount.d * math.sin(yaw + mount.phi)
    theta = wrap_angle(line.heading - yaw - mount.beta)
    rho = mount.gamma * line.signed_distance(cam_x, cam_y)
    return rho, theta


def features_from_points(p_start: Sequence[float], p_end: Sequence[float]) -> tuple[float, float]:
    """
    Return (rho, theta) of the image-plane line through two {Im} points.

    Travelled from ``p_start`` to ``p_end``.
    """
    p0 = np.asarray(p_start, dtype=float)
    p1 = np.asarray(p_end, dtype=float)
    t = p1 - p0
    if not np.all(np.isfinite(t)) or not np.all(np.isfinite(p0)) or np.hypot(*t) == 0.0:
        raise ValueError("two distinct finite points are needed to define a line")
    theta = math.atan2(t[1], t[0])
    rho = -math.sin(theta) * p0[0] + math.cos(theta) * p0[1]
    return rho, theta


def ground_to_image_plane(points_xy: np.ndarray, mount: CameraMount) -> np.ndarray:
    """Ground points given in the camera mounting frame [m] (N x 2) to {Im} coordinates."""
    return mount.gamma * np.asarray(points_xy, dtype=float)


@dataclass(frozen=True)
class CameraIntrinsics:
    """
    Pixel geometry in the CameraInfo convention.

    K = [fx 0 cx; 0 fy cy; 0 0 1], plumb_bob distortion (k1, k2, p1, p2, k3) or none.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        require_positive(fx=self.fx, fy=self.fy)
        require_finite(cx=self.cx, cy=self.cy)
        require_finite(**{f"distortion[{i}]": v for i, v in enumerate(self.distortion)})

    @classmethod
    def from_fov(cls, width: int, height: int, horizontal_fov: float) -> "CameraIntrinsics":
        """Square pixels, principal point at the image centre, no distortion."""
        if not 0.0 < horizontal_fov < math.pi:
            raise ValueError(f"horizontal_fov must be in (0, pi), got {horizontal_fov}")
        f = (width / 2.0) / math.tan(horizontal_fov / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    @classmethod
    def from_camera_info(cls, width: int, height: int, k: Sequence[float],
                         d: Sequence[float] = ()) -> "CameraIntrinsics":
        """From sensor_msgs/CameraInfo's width, height, row-major K and D."""
        if len(k) != 9:
            raise ValueError(f"K must have 9 elements, got {len(k)}")
        return cls(int(width), int(height), float(k[0]), float(k[4]), float(k[2]), float(k[5]),
                   tuple(float(v) for v in d))

    @property
    def k_matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def has_distortion(self) -> bool:
        return any(v != 0.0 for v in self.distortion)

    def pixels_to_normalized(self, uv: np.ndarray) -> np.ndarray:
        """
        Convert pixel coordinates to undistorted normalised optical coordinates (x_n, y_n).

        Pixels are N x 2, u right, v down.
        """
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        if self.has_distortion:
            import cv2  # only needed for distorted cameras

            # the default 5 iterations leave ~1e-4 px errors at the corners
            criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
            pts = cv2.undistortPoints(uv.reshape(-1, 1, 2), self.k_matrix,
                                      np.asarray(self.distortion, dtype=float),
                                      None, None, None, criteria)
            return pts.reshape(-1, 2)
        return np.column_stack(((uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy))

    def normalized_to_pixels(self, xy_n: np.ndarray) -> np.ndarray:
        """Normalised optical coordinates (N x 2) to (distorted) pixel coordinates."""
        xy_n = np.asarray(xy_n, dtype=float).reshape(-1, 2)
        x, y = xy_n[:, 0], xy_n[:, 1]
        if self.has_distortion:
            k1, k2, p1, p2, k3 = (tuple(self.distortion) + (0.0,) * 5)[:5]
            r2 = x * x + y * y
            radial = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 ** 3
            x, y = (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                    y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)
        return np.column_stack((self.fx * x + self.cx, self.fy * y + self.cy))

    def pixels_to_image_plane(self, uv: np.ndarray) -> np.ndarray:
        """Pixels to {Im} coordinates (top-down, forward/left; see module docstring)."""
        n = self.pixels_to_normalized(uv)
        return np.column_stack((-n[:, 1], -n[:, 0]))

    def image_plane_to_pixels(self, p_im: np.ndarray) -> np.ndarray:
        p_im = np.asarray(p_im, dtype=float).reshape(-1, 2)
        return self.normalized_to_pixels(np.column_stack((-p_im[:, 1], -p_im[:, 0])))


# ---- sensor_msgs/CameraInfo: which calibrations the pin-hole model above can use ----------
# Distortion models whose coefficients are the (k1, k2, p1, p2, k3, ...) OpenCV order.
SUPPORTED_DISTORTION_MODELS = ("", "plumb_bob", "rational_polynomial")
# the lengths of D that OpenCV's distortion model takes (k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4
# [tx ty]]]]); plumb_bob sends 5, rational_polynomial 8
OPENCV_DISTORTION_LENGTHS = (4, 5, 8, 12, 14)
# Plausible field of view per image axis, 2 atan(size / (2 f)): a pin-hole camera sees less
# than 180 deg; fx = 1e-6 px on 640 px would be 180 - 1e-7 deg and give rho ~ 1e7.
MIN_FIELD_OF_VIEW = math.radians(0.1)
MAX_FIELD_OF_VIEW = math.radians(179.0)


def field_of_view(size: int, focal: float) -> float:
    """Angle [rad] that ``size`` pixels span at focal length ``focal`` [px]."""
    return 2.0 * math.atan2(0.5 * size, focal)


def check_focal_lengths(intrinsics: CameraIntrinsics) -> None:
    """Raise ValueError unless fx, fy give a field of view in [0.1, 179] deg on the image size."""
    for axis, size, focal in (("fx", intrinsics.width, intrinsics.fx),
                              ("fy", intrinsics.height, intrinsics.fy)):
        fov = field_of_view(size, focal)
        if not MIN_FIELD_OF_VIEW <= fov <= MAX_FIELD_OF_VIEW:
            raise ValueError(
                f"{axis} = {focal:g} px on {size} px is a {math.degrees(fov):.4g} deg field of "
                f"view, outside [{math.degrees(MIN_FIELD_OF_VIEW):g}, "
                f"{math.degrees(MAX_FIELD_OF_VIEW):g}] deg: not a plausible calibration")


def validate_camera_info(width: int, height: int, k: Sequence[float], d: Sequence[float] = (),
                         distortion_model: str = "plumb_bob", binning_x: int = 0,
                         binning_y: int = 0, roi_width: int = 0,
                         roi_height: int = 0) -> CameraIntrinsics:
    """
    Build the intrinsics of a CameraInfo given as its plain fields; ValueError naming the problem.

    Other distortion models are accepted only when every coefficient is zero; binning and a
    calibration ROI are not supported (the calibration must be the full-resolution one);
    the focal lengths must give a plausible field of view (:func:`check_focal_lengths`).
    """
    if distortion_model not in SUPPORTED_DISTORTION_MODELS and any(v != 0.0 for v in d):
        raise ValueError(f"unsupported distortion model '{distortion_model}' "
                         "(plumb_bob supported)")
    if any(v != 0.0 for v in d) and len(d) not in OPENCV_DISTORTION_LENGTHS:
        raise ValueError(f"D has {len(d)} coefficients; a distortion model takes "
                         f"{', '.join(map(str, OPENCV_DISTORTION_LENGTHS))} (plumb_bob: 5)")
    if binning_x > 1 or binning_y > 1 or roi_width or roi_height:
        raise ValueError("binning/roi is not supported (publish the full-resolution calibration)")
    intrinsics = CameraIntrinsics.from_camera_info(width, height, k, d)
    check_focal_lengths(intrinsics)
    return intrinsics


def optical_to_image_plane(x_n: np.ndarray, y_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    {Im} coordinates of normalised optical coordinates: (x_im, y_im) = (-y_n, -x_n).

    Arrays or floats; see the module docstring for the frames.
    """
    return -y_n, -x_n
