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
The line detector's parameters: one spec each, next to the config they build.

``LINE_DETECTOR_PARAMETERS`` is what the ``line_detector`` node declares (docs/line_detector.md
shows its ``markdown_table()``): the fields of :class:`DetectorConfig` (the ROI as four
integers), plus how the node reads images (``color_channel``, QoS) and whether it publishes the
debug image. The builder makes a :class:`LineDetectorSettings`; DetectorConfig stays the
validator of the detection fields.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

from . import CHANNELS, POLARITIES, DetectorConfig
from ...parameters import ParameterSet, ParamSpec

ROI = ("roi_x", "roi_y", "roi_width", "roi_height")
RELIABILITIES = ("reliable", "best_effort")
_D = DetectorConfig()


@dataclass(frozen=True)
class LineDetectorSettings:
    """Everything the line_detector node is configured with."""

    detector: DetectorConfig = DetectorConfig()
    color_channel: str = "auto"               # also in DetectorConfig (the same parameter)
    publish_debug_image: bool = False
    image_qos_reliability: str = "reliable"   # image and CameraInfo subscriptions
    image_qos_depth: int = 5

    def __post_init__(self) -> None:
        if self.color_channel not in CHANNELS:
            raise ValueError(f"color_channel must be one of {CHANNELS}, "
                             f"got {self.color_channel!r}")
        if self.image_qos_reliability not in RELIABILITIES:
            raise ValueError(f"image_qos_reliability must be one of {RELIABILITIES}, "
                             f"got {self.image_qos_reliability!r}")
        if self.image_qos_depth < 1:
            raise ValueError(f"image_qos_depth must be >= 1, got {self.image_qos_depth}")


def _build(values: Mapping[str, Any]) -> LineDetectorSettings:
    detector = DetectorConfig(roi=tuple(values[n] for n in ROI),
                              **{f.name: values[f.name] for f in fields(DetectorConfig)
                                 if f.name in values})
    return LineDetectorSettings(detector, values["color_channel"], values["publish_debug_image"],
                                values["image_qos_reliability"], values["image_qos_depth"])


def _roi(name: str, default: int, text: str) -> ParamSpec:
    return ParamSpec(name, default, f"region of interest: {text}", "px", 0, 100000)


LINE_DETECTOR_PARAMETERS: ParameterSet[LineDetectorSettings] = ParameterSet((
    ParamSpec("polarity", _D.polarity,
              "'auto': decided per frame (kept while tracking); 'dark': tape darker than the "
              "floor; 'light': brighter", choices=POLARITIES),
    ParamSpec("tape_width_m", _D.tape_width_m,
              "tape width, turned into pixels with CameraInfo's focal length and camera_height",
              "m", 0.001, 1.0),
    ParamSpec("camera_height", _D.camera_height,
              "camera above the floor (downward camera)", "m", 0.01, 100.0),
    ParamSpec("tape_width_px", _D.tape_width_px,
              "expected tape width; 0 = from tape_width_m (0.05 m from 1 m with f = 160 px: 8), "
              "> 0 overrides it", "px", 0.0, 200.0),
    ParamSpec("tape_width_search", _D.tape_width_search,
              "no line at the expected width: one more pass at the width the best candidate "
              "measured (1/3 to 3 x the expected: camera_height wrong or unset), then the same "
              "from 3 x the expected (a camera far lower than camera_height), kept while "
              "tracking; a line found there needs confidence >= max(min_confidence, 0.75) on "
              "its own evidence and must confirm that width (a clear grey line off the "
              "expected width gets that pass before the colour channels are searched, and ends "
              "the search there with 0.9)"),
    ParamSpec("color_channel", _D.color_channel,
              "colour images: 'auto' (luma, chroma or the tape/floor colour direction, per "
              "frame), 'gray' (luma) or one channel (orange on grey: blue)", choices=CHANNELS),
    ParamSpec("downsample", _D.downsample,
              "pyramid levels processed below full resolution (1 = half); -1 = auto (the tape "
              "stays >= 4 processing pixels wide, or >= 2 while the image keeps 240 on its "
              "shorter side)", "", -1, 3),
    ParamSpec("smoothing_sigma", _D.smoothing_sigma,
              "Gaussian smoothing sigma at the processing resolution; 0 = off", "px", 0.0, 10.0),
    ParamSpec("background_kernel_factor", _D.background_kernel_factor,
              "background flattening square = this x tape width", "", 1.5, 20.0),
    ParamSpec("normalize_illumination", _D.normalize_illumination,
              "divide the tape contrast by the local floor level (uneven lighting)"),
    ParamSpec("line_filter", _D.line_filter,
              "oriented line filters before thresholding: find the tape on heavily textured "
              "floors (blotches as dark as the tape); about 1 ms more per 640x480 frame"),
    ParamSpec("threshold", _D.threshold,
              "fixed threshold on the flattened contrast; 0 = automatic (Otsu with a noise floor)",
              "grey levels", 0.0, 255.0),
    ParamSpec("noise_factor", _D.noise_factor,
              "automatic threshold >= background median + this x noise sigma", "", 0.0, 20.0),
    ParamSpec("min_contrast", _D.min_contrast,
              "automatic threshold never below this", "grey levels", 0.0, 255.0),
    ParamSpec("min_length_px", _D.min_length_px,
              "shortest tape support accepted as a line; 0 = auto (5 tape widths, down to 2.5 "
              "in a small image)", "px", 0.0, 10000.0),
    ParamSpec("min_confidence", _D.min_confidence,
              "confidence (calibrated: the probability that the line is right) below this -> "
              "no line; while tracking, a line that continues the tracked one with this much "
              "ends the search (a new line needs 0.9)", "", 0.0, 1.0),
    _roi("roi_x", _D.roi[0], "left column"),
    _roi("roi_y", _D.roi[1], "top row"),
    _roi("roi_width", _D.roi[2], "width; 0 = to the right edge"),
    _roi("roi_height", _D.roi[3], "height; 0 = to the bottom edge"),
    ParamSpec("forward_direction", _D.forward_direction,
              "the first frame's direction of travel is within +-90 deg of this (0 = camera "
              "forward = image up); setting it restarts the tracking", "rad", -math.pi, math.pi),
    ParamSpec("continuity_timeout", _D.continuity_timeout,
              "without a line for longer than this, the direction is re-initialised from "
              "forward_direction", "s", 0.0, 3600.0),
    ParamSpec("max_jump_theta", _D.max_jump_theta,
              "a candidate this close (and within max_jump_rho) to the previous line is "
              "preferred over a longer one", "rad", 0.01, math.pi),
    ParamSpec("max_jump_rho", _D.max_jump_rho,
              "see max_jump_theta", "image-plane units", 0.001, 10.0),
    ParamSpec("unwrap_theta", _D.unwrap_theta,
              "publish theta continuous (unwrapped) instead of wrapped to [-pi, pi)"),
    ParamSpec("publish_debug_image", False,
              "publish line_detector/debug_image (bgr8, the line drawn on the frame)"),
    ParamSpec("image_qos_reliability", "reliable",
              "image and CameraInfo subscription reliability; best_effort also matches "
              "best-effort cameras but drops large frames without a big shared-memory segment",
              choices=RELIABILITIES, read_only=True),
    ParamSpec("image_qos_depth", 5, "image subscription queue depth", "", 1, 100,
              read_only=True),
), _build)
