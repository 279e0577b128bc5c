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
The line detector node's processing without ROS: what turns a frame into features.

One :class:`FeaturePipeline` holds the objects the ``line_detector`` node runs, built from its
parameters (:data:`NODE_PARAMETERS`): the line detector, behind the ground projection for a
tilted mount (``ground_projection``), and the curvature estimator (``curvature_enabled``). The
node wraps it in messages; the sweep's ``core`` fidelity (``sim_node/closed_loop.py``) calls it
directly, so both read a frame the same way.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from ..geometry.camera import CameraIntrinsics
from .curvature import (CURVATURE_PARAMETERS, CurvatureConfig, CurvatureSettings, CurveEstimator,
                        CurveMeasurement)
from .ground_detection import NODE_PARAMETERS as MOUNTED_PARAMETERS
from .ground_detection import GroundLineDetector, MountedDetectorSettings
from .centreline import CurveFeatures
from .detector import FloorMount
from .detector import LineDetector as FloorLineDetector
from .line_detection import LineDetector, LineMeasurement, decode_frame
from .line_detection.params import LineDetectorSettings
from .tape_path import EMPTY_PATH, detected_path
from ..parameters import ParameterSet, ParamSpec, merge_sets, pick

PIPELINES = ("floor", "legacy")
PIPELINE_PARAMETERS: ParameterSet[str] = ParameterSet((
    ParamSpec("detector_pipeline", "legacy", "floor: ground plane first (any mount, the tape's "
              "width found, curve features from the same fit); legacy: the straight-line, "
              "ground-projection and curvature detectors", choices=PIPELINES, read_only=True),
), lambda v: v["detector_pipeline"])

# the legacy detectors' own parameters: accepted under ``floor`` (old files keep working),
# without an effect there
LEGACY_ONLY = ("tape_width_search", "downsample", "smoothing_sigma", "background_kernel_factor",
               "normalize_illumination", "line_filter", "threshold", "noise_factor",
               "min_contrast", "max_jump_rho", "ground_method", "ground_resolution",
               "curvature_end_margin", "curvature_min_pixels")


def _build(v) -> tuple:
    kind = v["detector_pipeline"]
    ignored = tuple(n for n in LEGACY_ONLY if kind == "floor" and v[n] != _DEFAULTS[n])
    return (MOUNTED_PARAMETERS.builder(pick(v, MOUNTED_PARAMETERS.names)),
            CURVATURE_PARAMETERS.builder(pick(v, CURVATURE_PARAMETERS.names)), kind, ignored)


# the node's parameters: the line detector's with the believed mount, the curvature output's
# and the pipeline's
NODE_PARAMETERS = merge_sets(MOUNTED_PARAMETERS, CURVATURE_PARAMETERS, PIPELINE_PARAMETERS,
                             builder=_build)
_DEFAULTS = NODE_PARAMETERS.defaults()

PipelineConfig = tuple[MountedDetectorSettings, CurvatureSettings, str, tuple[str, ...]]


def floor_mount(mounted: MountedDetectorSettings, curvature: CurvatureSettings) -> FloorMount:
    """Return the floor detector's mount: the believed one with ground_projection, else down."""
    g = mounted.ground
    if not g.enabled:
        return FloorMount(window=curvature.window)
    return FloorMount(g.extrinsics, g.virtual_height, g.max_lookahead, curvature.window)


def curve_config(settings: LineDetectorSettings, curvature: CurvatureSettings) -> CurvatureConfig:
    """Configure the curvature estimator for the tape the line detector is configured for."""
    d = settings.detector
    return curvature.estimator_config(d.polarity, d.tape_width_px, d.forward_direction,
                                      d.tape_width_m, d.camera_height)


class FeaturePipeline:
    """The line (downward camera or any mount) and, when enabled, the curve of each frame."""

    def __init__(self, config: PipelineConfig) -> None:
        mounted, curvature, kind, ignored = config
        self._mounted = mounted
        # said once, at start: what an old parameter file sets to no effect
        self.notice = (f"detector_pipeline floor: {', '.join(ignored)} belong to the legacy "
                       "detectors and have no effect (docs/line_detector.md)" if ignored else "")
        self.curvature = curvature
        self.floor = (FloorLineDetector(mounted.detector.detector,
                                        floor_mount(mounted, curvature))
                      if kind == "floor" else None)
        self.detector = self.floor or LineDetector(mounted.detector.detector)
        # any rigid mount: the tape mapped to the floor, the virtual camera's features
        self.ground = (GroundLineDetector(mounted.ground, mounted.detector.detector)
                       if mounted.ground.enabled and self.floor is None else None)
        self.curve = CurveEstimator(curve_config(mounted.detector, curvature))

    @property
    def settings(self) -> LineDetectorSettings:
        return self._mounted.detector

    def reconfigure(self, config: PipelineConfig, changed: frozenset[str]) -> None:
        """Apply new parameters from the next frame on (the tracking state is kept)."""
        mounted, self.curvature = config[:2]  # the pipeline is read-only
        self._mounted = mounted
        settings = mounted.detector
        if self.floor is not None:
            self.floor.config = settings.detector
            self.floor.mount = floor_mount(mounted, self.curvature)
            if "forward_direction" in changed:
                self.reset()
            return
        self.curve.config = curve_config(settings, self.curvature)
        if "forward_direction" in changed or "curvature_enabled" in changed:
            self.curve.reset()
        self.detector.config = settings.detector
        if self.ground is not None:
            self.ground.reconfigure(mounted.ground, settings.detector)
        if "forward_direction" in changed:
            self.reset()  # a new reference direction applies from the next frame

    def reset(self) -> None:
        """Forget the tracked line (stamps restarted, a new reference direction)."""
        self.detector.reset()
        if self.ground is not None:
            self.ground.reset()

    def prepare(self, intrinsics: CameraIntrinsics) -> str:
        """
        Do the per-camera work when a CameraInfo arrives or changes, off the image path.

        Returns '' or why the believed mount does not fit this camera (then no line).
        """
        if self.floor is not None:
            g = self._mounted.ground
            if g.image_width and (g.image_width, g.image_height) != (intrinsics.width,
                                                                     intrinsics.height):
                return (f"the believed mount is for {g.image_width}x{g.image_height} images, "
                        f"CameraInfo says {intrinsics.width}x{intrinsics.height}")
            return self.floor.prepare(intrinsics)
        if self.ground is None:
            self.detector.prepare(intrinsics)
            return ""
        return self.ground.check_camera(intrinsics)

    def decode(self, data, width: int, height: int, step: int, encoding: str,
               is_bigendian: bool = False) -> tuple[np.ndarray, str]:
        """
        Decode a sensor_msgs/Image buffer: (image, channel order '' | 'rgb' | 'bgr').

        ``color_channel`` auto keeps the colours; otherwise one grey channel. Raises
        ImageFormatError for a buffer that is no image.
        """
        return decode_frame(data, width, height, step, encoding, is_bigendian,
                            self.settings.color_channel)

    def line(self, image: np.ndarray, intrinsics: CameraIntrinsics, stamp: float | None,
             channel_order: str = "rgb") -> LineMeasurement:
        """Measure the line of a decoded frame (8-bit grey, or colour in ``channel_order``)."""
        return (self.ground or self.detector).process(image, intrinsics, stamp, channel_order)

    def camera_height_hint(self) -> float | None:
        """Return the camera height the tracked tape implies (downward camera only), or None."""
        return None if self.ground is not None else self.detector.camera_height_hint()

    def view_problem(self) -> str:
        """Return why the camera's floor view cannot hold the configured tape ('' if it can)."""
        return "" if self.floor is None else self.floor.view_problem()

    def curve_of(self, gray: np.ndarray, intrinsics: CameraIntrinsics) -> CurveMeasurement:
        """Measure the tape's curve in the frame's grey image (``curvature_enabled``)."""
        if self.floor is not None:
            return curve_measurement(self.floor.last_curve, self.floor.last_tape)
        return self.curve.process(gray, intrinsics)

    def tape_end(self) -> tuple[float, float]:
        """Return (arc length to the visible end or inf, visible length ahead); NaN: no tape."""
        curve = None if self.floor is None else self.floor.last_curve
        if curve is None:
            return math.nan, 0.0
        return curve.end_distance_m, curve.visible_length_m

    def tape_path(self) -> np.ndarray:
        """Return the tape in view as (N, 3) x, y, yaw in base_link (tape_path.py); empty: none."""
        if self.floor is None:
            return EMPTY_PATH
        return detected_path(self.floor, self._mounted.ground.extrinsics)


def curve_measurement(curve: CurveFeatures | None, tape) -> CurveMeasurement:
    """Return the floor detector's curve as the curvature estimator's measurement."""
    if curve is None:
        return CurveMeasurement.none("no line")
    path_end = curve.end_distance_m < tape.width_m
    if path_end:
        return CurveMeasurement.none("the tape ends before the reference point", path_end=True)
    return CurveMeasurement(True, curve.rho, curve.theta, curve.kappa, float(tape.confidence),
                            curve.covariance, support=len(tape.points_m))


def grey_of(image: np.ndarray, order: str) -> np.ndarray:
    """Convert a decoded frame to one grey channel (what the curvature estimator reads)."""
    if image.ndim == 2:
        return image
    code = cv2.COLOR_RGB2GRAY if order == "rgb" else cv2.COLOR_BGR2GRAY
    return cv2.cvtColor(np.ascontiguousarray(image[..., :3]), code)
