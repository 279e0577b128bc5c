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
The line_detector node's parameters, one spec each, and the settings they build.

:data:`NODE_PARAMETERS` is what the node declares (docs/line_detector.md shows its
``markdown_table()``): the detection fields of :class:`DetectorConfig`
(``config.DETECTOR_PARAMETERS``), how the node reads images and whether it draws the debug
image (:data:`LINE_DETECTOR_PARAMETERS` builds those into :class:`LineDetectorSettings`), the
believed mount (:data:`MOUNT_PARAMETERS`), the curve output (:data:`CURVE_PARAMETERS`) and the
retired parameters of the removed detectors (:data:`RETIRED`: accepted, without an effect, named
once at start). The builder makes a :class:`NodeSettings`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from .config import DETECTOR_PARAMETERS, DetectorConfig
from ..geometry.mount import CameraExtrinsics, mount_specs
from ..parameters import ParameterError, ParameterSet, ParamSpec, merge_sets, pick, spec_defaults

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
    """The detection parameters and how the node reads images."""

    detector: DetectorConfig = DetectorConfig()
    color_channel: str  # also in DetectorConfig (the same parameter)
    publish_debug_image: bool
    image_qos_reliability: str  # image and CameraInfo
    image_qos_depth: int
    image_transport: str  # raw | compressed

    def __post_init__(self) -> None:
        DETECTOR_PARAMETERS["color_channel"].check(self.color_channel)
        NODE_OWN_PARAMETERS.check_fields(self)


def _build_line(values: Mapping[str, Any]) -> LineDetectorSettings:
    detector = DETECTOR_PARAMETERS.builder(pick(values, DETECTOR_PARAMETERS.names))
    return LineDetectorSettings(detector, values["color_channel"],
                                **pick(values, NODE_OWN_PARAMETERS.names))


LINE_DETECTOR_PARAMETERS: ParameterSet[LineDetectorSettings] = merge_sets(
    DETECTOR_PARAMETERS, NODE_OWN_PARAMETERS, builder=_build_line)


@dataclass(frozen=True)
class MountSettings:
    """The believed mount: straight down at camera_height, or any rigid mount."""

    enabled: bool = False                  # False: straight down at camera_height (the paper)
    extrinsics: CameraExtrinsics = CameraExtrinsics()  # believed mount in base_link
    virtual_height: float = 1.0            # h_v of the virtual camera [m]: gamma = 1 / h_v
    max_lookahead: float = 0.0             # [m] ahead of base_link; 0 = all the visible floor
    image_width: int = 0                   # the calibration the mount is for; 0 = any
    image_height: int = 0
    memory: float = 0.5                    # [m] of tape behind the view, moved by odometry

    def __post_init__(self) -> None:
        if self.enabled and self.extrinsics.optical_axis[2] >= 0.0:
            raise ValueError(f"camera_pitch {self.extrinsics.pitch:.3f} rad (roll "
                             f"{self.extrinsics.roll:.3f}) looks up or level: the believed "
                             "mount's optical axis must point at the floor (pitch > 0 looks "
                             "down)")


def _build_mount(values: Mapping[str, Any]) -> MountSettings:
    values = {"camera_height": 1.0, **values}
    d, phi = values["camera_d"], values["camera_phi"]
    extrinsics = CameraExtrinsics(d * math.cos(phi), d * math.sin(phi), values["camera_height"],
                                  values["camera_roll"], values["camera_pitch"],
                                  values["camera_beta"])
    return MountSettings(values["ground_projection"], extrinsics,
                         values["virtual_camera_height"], values["max_lookahead"],
                         values["mount_image_width"], values["mount_image_height"],
                         values["odometry_memory"])


# the believed mount (its height is the detector's camera_height)
MOUNT_PARAMETERS: ParameterSet[MountSettings] = ParameterSet((
    ParamSpec("ground_projection", False, "the believed mount is camera_d, camera_phi, "
              "camera_beta, camera_pitch, camera_roll at camera_height: publish the virtual "
              "downward camera's features (any rigid mount); false = a camera straight down "
              "at camera_height over the robot's centre (the paper)", read_only=True),
    *mount_specs("camera_d", "camera_phi", "camera_beta", "camera_pitch", "camera_roll",
                 "virtual_camera_height", read_only=True),
    ParamSpec("max_lookahead", 0.0, "search the floor up to this far ahead of base_link; 0 = "
              "all the visible floor", "m", 0.0, 100.0, read_only=True),
    ParamSpec("mount_image_width", 0, "image width the believed mount is for; 0 = any", "px",
              0, 100000, read_only=True),
    ParamSpec("mount_image_height", 0, "image height the believed mount is for; 0 = any",
              "px", 0, 100000, read_only=True),
    ParamSpec("odometry_memory", 0.5, "with ground_projection: keep this much of the tape seen "
              "in earlier frames behind the view, carried by odometry (odom), so that a "
              "forward camera's features at base_link rest on tape seen there; 0 = off (the "
              "features extrapolated from the view)", "m", 0.0, 5.0, read_only=True),
), _build_mount)
MOUNT_NAMES = MOUNT_PARAMETERS.names + ("camera_height",)


@dataclass(frozen=True)
class CurveSettings:
    """The curve output: on or off, and the fit window around the reference point."""

    enabled: bool = False
    window: float = 0.8     # image-plane units of the features camera


CURVE_PARAMETERS: ParameterSet[CurveSettings] = ParameterSet((
    ParamSpec("curvature_enabled", False, "also publish curve_features: rho, theta and the "
              "image-plane curvature of the tape's tangent at the reference point, from the "
              "same centreline fit as line_features (docs/curved_paths.md)"),
    ParamSpec("curvature_window", 0.8, "half length of the centreline window the curvature is "
              "fitted in, around the reference point, image-plane units (m at h = 1 m)", "",
              0.05, 10.0),
), lambda v: CurveSettings(v["curvature_enabled"], v["curvature_window"]))

# the removed detectors' parameters (issue 28): accepted so that old files keep working,
# without an effect; (name, the type's value any file may hold)
RETIRED = (("tape_width_search", True), ("downsample", -1), ("smoothing_sigma", 1.0),
           ("background_kernel_factor", 3.0), ("normalize_illumination", True),
           ("line_filter", False), ("threshold", 0.0), ("noise_factor", 4.0),
           ("min_contrast", 8.0), ("max_jump_rho", 0.3), ("ground_method", "rectify"),
           ("ground_resolution", 0.0025), ("curvature_end_margin", 0.06),
           ("curvature_min_pixels", 60))
PIPELINES = ("floor", "legacy")
RETIRED_PARAMETERS: ParameterSet[tuple[str, ...]] = ParameterSet((
    *(ParamSpec(name, default, "retired with the legacy detectors: no effect (delete it)")
      for name, default in RETIRED),
    ParamSpec("detector_pipeline", "floor", "retired: floor, the only pipeline; legacy is "
              "refused (delete it)", choices=PIPELINES, read_only=True),
), lambda v: tuple(name for name, default in RETIRED if v[name] != default))


def check_pipeline(value: str) -> None:
    """Refuse ``detector_pipeline: legacy`` with what to do instead."""
    if value == "legacy":
        raise ParameterError("detector_pipeline", "legacy: the legacy detectors were removed "
                             "(issue 28); delete the line: the floor pipeline is the only one "
                             "(docs/line_detector.md)")


@dataclass(frozen=True)
class NodeSettings:
    """Everything the line_detector node is configured with."""

    line: LineDetectorSettings
    mount: MountSettings
    curve: CurveSettings
    retired: tuple[str, ...] = ()   # retired parameters a file set to no effect


def _build(values: Mapping[str, Any]) -> NodeSettings:
    check_pipeline(values["detector_pipeline"])
    return NodeSettings(LINE_DETECTOR_PARAMETERS.builder(pick(values,
                                                              LINE_DETECTOR_PARAMETERS.names)),
                        _build_mount(pick(values, MOUNT_NAMES)),
                        CURVE_PARAMETERS.builder(pick(values, CURVE_PARAMETERS.names)),
                        RETIRED_PARAMETERS.builder(pick(values, RETIRED_PARAMETERS.names)))


# What the line_detector node declares.
NODE_PARAMETERS: ParameterSet[NodeSettings] = merge_sets(
    LINE_DETECTOR_PARAMETERS, MOUNT_PARAMETERS, CURVE_PARAMETERS, RETIRED_PARAMETERS,
    builder=_build)
