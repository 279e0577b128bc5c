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
from ...geometry.mount import mount_specs
from ...parameters import ParameterError, ParameterSet, ParamSpec, spec_defaults


POLARITIES = ("auto", "dark", "light")
CHANNELS = ("auto", "gray", "red", "green", "blue")
ROI = ("roi_x", "roi_y", "roi_width", "roi_height")

# The one home of the detection fields' defaults, ranges and descriptions (the node's
# parameters, line_detection.params, add the ROI as four integers and the node's own).
DETECTOR_PARAMETERS: ParameterSet[DetectorConfig] = ParameterSet((
    ParamSpec("polarity", "auto",
              "'auto': decided per frame (kept while tracking); 'dark': tape darker than the "
              "floor; 'light': brighter", choices=POLARITIES),
    ParamSpec("tape_width_m", 0.05,
              "tape width, turned into pixels with CameraInfo's focal length and camera_height",
              "m", 0.001, 1.0),
    *mount_specs("camera_height", read_only=False),
    ParamSpec("tape_width_px", 0.0,
              "expected tape width; 0 = from tape_width_m (0.05 m from 1 m with f = 160 px: 8), "
              "> 0 overrides it (at least 1)", "px", 0.0, 200.0),
    ParamSpec("tape_width_search", True,
              "no line at the expected width: one more pass at the width the best candidate "
              "measured (1/3 to 3 x the expected: camera_height wrong or unset), then the same "
              "from 3 x the expected (a camera far lower than camera_height), kept while "
              "tracking; a line found there needs confidence >= max(min_confidence, 0.75) on "
              "its own evidence and must confirm that width (a clear grey line off the "
              "expected width gets that pass before the colour channels are searched, and ends "
              "the search there with 0.9)"),
    ParamSpec("color_channel", "auto",
              "colour images: 'auto' (luma, chroma or the tape/floor colour direction, per "
              "frame), 'gray' (luma) or one channel (orange on grey: blue)", choices=CHANNELS),
    ParamSpec("downsample", -1,
              "pyramid levels processed below full resolution (1 = half); -1 = auto (the tape "
              "stays >= 4 processing pixels wide, or >= 2 while the image keeps 240 on its "
              "shorter side)", "", -1, 3),
    ParamSpec("smoothing_sigma", 1.0,
              "Gaussian smoothing sigma at the processing resolution; 0 = off", "px", 0.0, 10.0),
    ParamSpec("background_kernel_factor", 3.0,
              "background flattening square = this x tape width", "", 1.5, 20.0),
    ParamSpec("normalize_illumination", True,
              "divide the tape contrast by the local floor level (uneven lighting)"),
    ParamSpec("line_filter", False,
              "oriented line filters before thresholding: find the tape on heavily textured "
              "floors (blotches as dark as the tape); about 1 ms more per 640x480 frame"),
    ParamSpec("threshold", 0.0,
              "fixed threshold on the flattened contrast; 0 = automatic (Otsu with a noise floor)",
              "grey levels", 0.0, 255.0),
    ParamSpec("noise_factor", 4.0,
              "automatic threshold >= background median + this x noise sigma", "", 0.0, 20.0),
    ParamSpec("min_contrast", 8.0,
              "automatic threshold never below this", "grey levels", 0.0, 255.0),
    ParamSpec("min_length_px", 0.0,
              "shortest tape support accepted as a line; 0 = auto (5 tape widths, down to 2.5 "
              "in a small image), else at least 2", "px", 0.0, 10000.0),
    ParamSpec("min_confidence", 0.5,
              "confidence (calibrated: the probability that the line is right) below this -> "
              "no line; while tracking, a line that continues the tracked one with this much "
              "ends the search (a new line needs 0.9)", "", 0.0, 1.0),
    *(ParamSpec(name, 0, f"region of interest: {text}", "px", 0, 100000) for name, text in zip(
        ROI, ("left column", "top row", "width; 0 = to the right edge",
              "height; 0 = to the bottom edge"))),
    ParamSpec("forward_direction", 0.0,
              "the first frame's direction of travel is within +-90 deg of this (0 = camera "
              "forward = image up); setting it restarts the tracking", "rad", -math.pi, math.pi),
    ParamSpec("continuity_timeout", 1.0,
              "without a line for longer than this, the direction is re-initialised from "
              "forward_direction", "s", 0.0, 3600.0),
    ParamSpec("max_jump_theta", 0.5,
              "a candidate this close (and within max_jump_rho) to the previous line is "
              "preferred over a longer one", "rad", 0.01, math.pi),
    ParamSpec("max_jump_rho", 0.3,
              "see max_jump_theta", "image-plane units", 0.001, 10.0),
    ParamSpec("unwrap_theta", False,
              "publish theta continuous (unwrapped) instead of wrapped to [-pi, pi)"),
), lambda values: DetectorConfig(roi=tuple(values[n] for n in ROI),
                                 **{n: v for n, v in values.items() if n not in ROI}))


@dataclass(frozen=True)
@spec_defaults(DETECTOR_PARAMETERS)
class DetectorConfig:
    """Detector parameters: DETECTOR_PARAMETERS (pixel sizes of the full-resolution image)."""

    polarity: str
    color_channel: str
    tape_width_m: float
    camera_height: float
    tape_width_px: float
    tape_width_search: bool
    # x, y, width, height: four parameters, one field
    roi: tuple[int, int, int, int] = tuple(DETECTOR_PARAMETERS.defaults()[n] for n in ROI)
    downsample: int
    smoothing_sigma: float
    background_kernel_factor: float
    normalize_illumination: bool
    line_filter: bool
    threshold: float
    noise_factor: float
    min_contrast: float
    min_length_px: float
    min_confidence: float
    forward_direction: float
    continuity_timeout: float
    max_jump_theta: float
    max_jump_rho: float
    unwrap_theta: bool
    max_candidates: int = 8  # components examined per frame, largest first (no parameter)

    def __post_init__(self) -> None:
        if len(self.roi) != 4:
            raise ParameterError("roi", f"must be 4 integers (x, y, width, height), "
                                        f"got {self.roi!r}")
        for spec in DETECTOR_PARAMETERS:
            value = (self.roi[ROI.index(spec.name)] if spec.name in ROI
                     else getattr(self, spec.name))
            spec.check(value)
        if not 1 <= self.max_candidates <= 64:
            raise ValueError(f"max_candidates must be in [1, 64], got {self.max_candidates}")
        # the two ranges with a gap: 0 switches the value to automatic
        if 0.0 < self.tape_width_px < 1.0:
            raise ValueError("tape_width_px must be 0 (from tape_width_m) or in [1, 200], "
                             f"got {self.tape_width_px}")
        if 0.0 < self.min_length_px < 2.0:
            raise ValueError("min_length_px must be 0 (5 tape widths) or in [2, 10000], "
                             f"got {self.min_length_px}")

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
