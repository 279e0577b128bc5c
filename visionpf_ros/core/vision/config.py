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

"""The line detector's parameters (validated) and its per-frame results: the line, the curve."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry.mount import mount_specs
from ..parameters import ParameterError, ParameterSet, ParamSpec, spec_defaults


POLARITIES = ("auto", "dark", "light")
CHANNELS = ("auto", "gray", "red", "green", "blue")
ROI = ("roi_x", "roi_y", "roi_width", "roi_height")

# The one home of the detection fields' defaults, ranges and descriptions (the node's
# parameters, ``settings``, add the ROI as four integers, the mount and the node's own).
DETECTOR_PARAMETERS: ParameterSet[DetectorConfig] = ParameterSet((
    ParamSpec("polarity", "auto",
              "'auto': decided per frame (kept while tracking); 'dark': tape darker than the "
              "floor, 'light': brighter (searched first, the other polarity after it)",
              choices=POLARITIES),
    ParamSpec("tape_width_m", 0.05,
              "the tape's expected width: a prior that orders the search and tightens the "
              "evidence, never a gate (the width is measured, and learned while tracking)",
              "m", 0.001, 1.0),
    *mount_specs("camera_height", read_only=False),
    ParamSpec("tape_width_px", 0.0,
              "expected tape width in the floor view's pixels; 0 = from tape_width_m, > 0 "
              "overrides it (at least 1)", "px", 0.0, 200.0),
    ParamSpec("color_channel", "auto",
              "colour images: 'auto' (luma, then the colour channel where the tape stands out "
              "most), 'gray' (luma) or one channel (orange on grey: blue) searched first",
              choices=CHANNELS),
    ParamSpec("min_length_px", 0.0,
              "shortest tape (along its centreline, floor-view pixels) accepted as a line; "
              "0 = no minimum beyond the finder's own, else at least 2", "px", 0.0, 10000.0),
    ParamSpec("min_confidence", 0.5,
              "confidence (calibrated: the probability that the line is right) below this -> "
              "no line", "", 0.0, 1.0),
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
              "a line whose direction differs from the tracked one by more than this is no "
              "line (also after a stop, until continuity_timeout)", "rad", 0.01, math.pi),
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
    # x, y, width, height: four parameters, one field
    roi: tuple[int, int, int, int] = tuple(DETECTOR_PARAMETERS.defaults()[n] for n in ROI)
    min_length_px: float
    min_confidence: float
    forward_direction: float
    continuity_timeout: float
    max_jump_theta: float
    unwrap_theta: bool

    def __post_init__(self) -> None:
        if len(self.roi) != 4:
            raise ParameterError("roi", f"must be 4 integers (x, y, width, height), "
                                        f"got {self.roi!r}")
        for spec in DETECTOR_PARAMETERS:
            value = (self.roi[ROI.index(spec.name)] if spec.name in ROI
                     else getattr(self, spec.name))
            spec.check(value)
        # the two ranges with a gap: 0 switches the value to automatic
        if 0.0 < self.tape_width_px < 1.0:
            raise ValueError("tape_width_px must be 0 (from tape_width_m) or in [1, 200], "
                             f"got {self.tape_width_px}")
        if 0.0 < self.min_length_px < 2.0:
            raise ValueError("min_length_px must be 0 (no minimum) or in [2, 10000], "
                             f"got {self.min_length_px}")

    def roi_in(self, width: int, height: int) -> tuple[int, int, int, int]:
        """ROI clipped to a width x height image: (x0, y0, x1, y1), x1/y1 exclusive."""
        x, y, w, h = (int(v) for v in self.roi)
        x1 = width if w == 0 else min(width, x + w)
        y1 = height if h == 0 else min(height, y + h)
        return min(x, width), min(y, height), x1, y1


@dataclass(frozen=True)
class LineMeasurement:
    """One frame's line. rho/theta are NaN and confidence 0 when no line was found."""

    found: bool
    rho: float = math.nan              # image-plane units (1/focal length)
    theta: float = math.nan            # [rad]
    confidence: float = 0.0
    reason: str = ""                   # why no line (empty when found)
    # diagnostics: the tape's first and last centre points, camera pixels (downward view only)
    endpoints_px: tuple[tuple[float, float], tuple[float, float]] | None = None
    support_px: float = 0.0            # visible tape length [floor-view px]
    inliers: int = 0                   # centre points of the fitted centreline
    polarity: str = ""                 # the tape's polarity in its channel ("dark" / "light")
    channel: str = ""                  # the channel it was found in: "gray", "red", ...
    width_px: float = 0.0              # measured tape width [floor-view px]
    features: tuple[float, ...] = ()   # evidence behind the confidence (tape.evidence order)
    tracked: bool = False              # found by the tracker, in the strip along the last tape

    @staticmethod
    def none(reason: str, **diag) -> "LineMeasurement":
        return LineMeasurement(False, reason=reason, **diag)


@dataclass(frozen=True)
class CurveMeasurement:
    """(rho, theta, kappa) of the tape's tangent at the reference point (``curve_features``)."""

    valid: bool
    rho: float = math.nan
    theta: float = math.nan
    kappa: float = math.nan          # image-plane curvature, positive turning left
    confidence: float = 0.0
    covariance: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))
    reason: str = ""
    support: int = 0                 # centre points of the fit
    path_end: bool = False           # the tape ends before the reference point

    @staticmethod
    def none(reason: str, **kw) -> "CurveMeasurement":
        return CurveMeasurement(False, reason=reason, **kw)
