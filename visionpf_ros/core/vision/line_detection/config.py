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

"""The detector's parameters (validated) and its per-frame result."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...geometry.camera import CameraIntrinsics


POLARITIES = ("auto", "dark", "light")
CHANNELS = ("auto", "gray", "red", "green", "blue")


@dataclass(frozen=True)
class DetectorConfig:
    """Detector parameters (pixel sizes refer to the full-resolution image)."""

    # "auto" (per frame), "dark" (tape darker than the floor), "light"
    polarity: str = "auto"
    # colour images: "auto", "gray" (luma), "red", "green", "blue"
    color_channel: str = "auto"
    # [m] tape width, turned into pixels with the focal length and camera_height
    tape_width_m: float = 0.05
    camera_height: float = 1.0         # [m] camera above the floor (a downward camera)
    tape_width_px: float = 0.0         # > 0: expected tape width [px], overrides tape_width_m
    # no line at the expected width: one more pass at the width the best candidate measured
    # (1/3 to 3 x the expected: a wrong or unset camera_height), then the same from 3 x the
    # expected (a camera far lower than camera_height), kept while tracking
    tape_width_search: bool = True
    # x, y, width, height [px]; width/height 0 = to the edge
    roi: tuple[int, int, int, int] = (0, 0, 0, 0)
    # pyramid levels processed below full resolution (0..3); -1 = auto
    downsample: int = -1
    smoothing_sigma: float = 1.0       # Gaussian sigma [px at the processing resolution]; 0 = off
    background_kernel_factor: float = 3.0  # flattening square = this x tape width
    normalize_illumination: bool = True    # divide the flattened contrast by the local floor level
    # oriented line filters before thresholding (heavy floor texture; +0.5 ms)
    line_filter: bool = False
    # > 0: fixed threshold on the flattened contrast [0..255]; 0 = automatic
    threshold: float = 0.0
    # automatic threshold >= background median + this x noise sigma
    noise_factor: float = 4.0
    min_contrast: float = 8.0          # automatic threshold never below this [levels]
    # shortest accepted tape support [px]; 0 = auto (5 tape widths, 2.5-5 in small images)
    min_length_px: float = 0.0
    min_confidence: float = 0.5        # below: no line
    forward_direction: float = 0.0     # [rad] first-frame direction of travel, within +-90 deg
    # [s] after this long without a line the direction is re-initialised
    continuity_timeout: float = 1.0
    # [rad] a candidate within this (and max_jump_rho) of the previous line is "continuous"
    max_jump_theta: float = 0.5
    max_jump_rho: float = 0.3          # [image-plane units]
    # True: theta continuous (may leave [-pi, pi)); False: wrapped
    unwrap_theta: bool = False
    max_candidates: int = 8            # components examined per frame (largest first)

    def __post_init__(self) -> None:
        def check(ok: bool, msg: str) -> None:
            if not ok:
                raise ValueError(msg)

        check(self.polarity in POLARITIES,
              f"polarity must be one of {POLARITIES}, got {self.polarity!r}")
        check(self.color_channel in CHANNELS,
              f"color_channel must be one of {CHANNELS}, got {self.color_channel!r}")
        for name in ("tape_width_m", "camera_height", "tape_width_px", "smoothing_sigma",
                     "background_kernel_factor",
                     "threshold", "noise_factor", "min_contrast", "min_length_px",
                     "min_confidence",
                     "forward_direction", "continuity_timeout", "max_jump_theta", "max_jump_rho"):
            value = getattr(self, name)
            check(isinstance(value, (int, float)) and math.isfinite(value),
                  f"{name} must be finite, got {value!r}")

        def in_range(name: str, lo: float, hi: float) -> None:
            value = getattr(self, name)
            check(lo <= value <= hi, f"{name} must be in [{lo:g}, {hi:g}], got {value}")

        in_range("tape_width_m", 0.001, 1.0)
        in_range("camera_height", 0.01, 100.0)
        check(self.tape_width_px == 0.0 or 1.0 <= self.tape_width_px <= 200.0,
              "tape_width_px must be 0 (from tape_width_m) or in [1, 200], "
              f"got {self.tape_width_px}")
        check(-1 <= self.downsample <= 3,
              f"downsample must be -1 (auto) or in [0, 3], got {self.downsample}")
        in_range("smoothing_sigma", 0.0, 10.0)
        in_range("background_kernel_factor", 1.5, 20.0)
        in_range("threshold", 0.0, 255.0)
        in_range("noise_factor", 0.0, 20.0)
        in_range("min_contrast", 0.0, 255.0)
        check(self.min_length_px == 0.0 or 2.0 <= self.min_length_px <= 10000.0,
              "min_length_px must be 0 (5 tape widths) or in [2, 10000], "
              f"got {self.min_length_px}")
        in_range("min_confidence", 0.0, 1.0)
        check(self.continuity_timeout >= 0.0,
              f"continuity_timeout must be >= 0, got {self.continuity_timeout}")
        check(0.0 < self.max_jump_theta <= math.pi,
              f"max_jump_theta must be in (0, pi], got {self.max_jump_theta}")
        check(self.max_jump_rho > 0.0, f"max_jump_rho must be > 0, got {self.max_jump_rho}")
        in_range("max_candidates", 1, 64)
        check(len(self.roi) == 4 and all(int(v) == v and v >= 0 for v in self.roi),
              f"roi must be 4 non-negative integers (x, y, width, height), got {self.roi!r}")

    def tape_width_in_pixels(self, intrinsics: CameraIntrinsics) -> float:
        """Return the tape width [px]: tape_width_px, or tape_width_m seen from camera_height."""
        if self.tape_width_px > 0.0:
            return float(self.tape_width_px)
        focal = 0.5 * (intrinsics.fx + intrinsics.fy)
        return float(np.clip(focal * self.tape_width_m / self.camera_height, 1.0, 200.0))

    def roi_in(self, width: int, height: int) -> tuple[int, int, int, int]:
        """ROI clipped to a width x height image: (x0, y0, x1, y1), x1/y1 exclusive."""
        x, y, w, h = (int(v) for v in self.roi)
        x1 = width if w == 0 else min(width, x + w)
        y1 = height if h == 0 else min(height, y + h)
        return min(x, width), min(y, height), x1, y1


@dataclass(frozen=True)
class LineMeasurement:
    """One frame's result. rho/theta are NaN and confidence 0 when no line was found."""

    found: bool
    rho: float = math.nan              # image-plane units (1/focal length)
    theta: float = math.nan            # [rad]
    confidence: float = 0.0
    reason: str = ""                   # why no line (empty when found)
    # diagnostics
    # along travel, distorted pixels
    endpoints_px: tuple[tuple[float, float], tuple[float, float]] | None = None
    support_px: float = 0.0            # tape length covered by pixels [px]
    coverage: float = 0.0              # support / visible chord
    contrast_to_noise: float = 0.0
    residual_px: float = 0.0           # weighted rms distance of the inliers to the line [px]
    inliers: int = 0
    threshold: float = 0.0             # used on the flattened contrast [levels]
    candidates: int = 0
    # the tape's polarity in the contrast channel ("dark" / "light")
    polarity: str = ""
    # contrast channel: "gray", "red", ..., "chroma1", "chroma2", "colour"
    channel: str = ""
    # fraction of cross-sections with both tape edges at a plausible width
    edge_pairs: float = 0.0
    width_px: float = 0.0              # measured tape width (median of the cross-sections) [px]
    hypotheses: int = 0                # (channel, polarity) pairs examined
    # evidence behind the confidence (CALIBRATION_FEATURES order)
    features: tuple[float, ...] = ()

    @staticmethod
    def none(reason: str, **diag) -> "LineMeasurement":
        return LineMeasurement(False, reason=reason, **diag)
