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
debug image. The detection fields' specs are ``config.DETECTOR_PARAMETERS``, which also give
:class:`DetectorConfig` its defaults and ranges; the builder makes a
:class:`LineDetectorSettings`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from .config import DETECTOR_PARAMETERS, DetectorConfig
from ...parameters import ParameterSet, ParamSpec, merge_sets, pick, spec_defaults

RELIABILITIES = ("reliable", "best_effort")

# the node's own parameters: how it reads images, whether it draws the debug image
NODE_OWN_PARAMETERS: ParameterSet[None] = ParameterSet((
    ParamSpec("publish_debug_image", False,
              "publish line_detector/debug_image (bgr8, the line drawn on the frame)"),
    ParamSpec("image_qos_reliability", "reliable",
              "image and CameraInfo subscription reliability; best_effort also matches "
              "best-effort cameras but drops large frames without a big shared-memory segment",
              choices=RELIABILITIES, read_only=True),
    ParamSpec("image_qos_depth", 5, "image subscription queue depth", "", 1, 100,
              read_only=True),
    ParamSpec("image_transport", "raw", "image_transport's name of the camera stream taken: "
              "raw (sensor_msgs/Image on camera/image_raw) or compressed "
              "(sensor_msgs/CompressedImage, png or jpeg, on camera/image_raw/compressed)",
              choices=("raw", "compressed"), read_only=True),
), lambda values: None)


@dataclass(frozen=True)
@spec_defaults(DETECTOR_PARAMETERS, NODE_OWN_PARAMETERS)
class LineDetectorSettings:
    """Everything the line_detector node is configured with."""

    detector: DetectorConfig = DetectorConfig()
    color_channel: str  # also in DetectorConfig (the same parameter)
    publish_debug_image: bool
    image_qos_reliability: str  # image and CameraInfo
    image_qos_depth: int
    image_transport: str  # raw | compressed

    def __post_init__(self) -> None:
        DETECTOR_PARAMETERS["color_channel"].check(self.color_channel)
        NODE_OWN_PARAMETERS.check_fields(self)


def _build(values: Mapping[str, Any]) -> LineDetectorSettings:
    detector = DETECTOR_PARAMETERS.builder(pick(values, DETECTOR_PARAMETERS.names))
    return LineDetectorSettings(detector, values["color_channel"],
                                **pick(values, NODE_OWN_PARAMETERS.names))


LINE_DETECTOR_PARAMETERS: ParameterSet[LineDetectorSettings] = merge_sets(
    DETECTOR_PARAMETERS, NODE_OWN_PARAMETERS, builder=_build)
