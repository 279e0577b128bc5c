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
The line detector node's input side without ROS: CameraInfo and image buffers to measurements.

:class:`CameraInput` keeps the intrinsics of the latest CameraInfo and says what is wrong with
it; :class:`FrameInput` turns one image buffer into the line's measurement and the
warnings to log, never raising: any problem is a warning and "no line", never stale
numbers. The node converts messages and logs; the processing is ``FeaturePipeline``'s.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

import numpy as np

from ..geometry.camera import CameraIntrinsics, validate_camera_info
from .detector_hints import TransportHint
from .config import CurveMeasurement, LineMeasurement
from .decoding import ImageFormatError
from .drawing import draw_detection
from .feature_pipeline import FeaturePipeline
from .features import Features


class CameraInput:
    """
    The detector's CameraInfo stream: the intrinsics of the latest one, or what is wrong.

    :meth:`update` takes a CameraInfo's fields (a repeated one costs a tuple comparison),
    validates them and prepares the pipeline for the camera, off the image path.
    """

    def __init__(self, pipeline: FeaturePipeline, info_topic: str) -> None:
        self._pipeline = pipeline
        self._topic = info_topic
        self._key: Optional[tuple] = None
        self._mount_problem = ""
        self.intrinsics: Optional[CameraIntrinsics] = None
        self.problem = f"no CameraInfo received on {info_topic}"

    @property
    def received(self) -> bool:
        """Tell whether any CameraInfo came."""
        return self._key is not None

    def update(self, key: tuple) -> tuple[str, str, bool]:
        """
        Take (width, height, k, d, distortion_model, binning_x, binning_y, roi w, roi h).

        Returns (kind, message, is_error) to log, message '' for nothing.
        """
        if key == self._key:
            return "", "", False
        self._key = key
        try:
            self.intrinsics = validate_camera_info(*key)
        except ValueError as exc:
            self.intrinsics, self.problem = None, f"invalid CameraInfo: {exc}"
            return "info", f"{self._topic}: {self.problem}", False
        self.problem = ""
        try:
            problem = self._pipeline.prepare(self.intrinsics)
        except Exception as exc:  # a detector bug must not take the node down
            return "detect", f"preparing the camera failed: {type(exc).__name__}: {exc}", False
        view = "" if problem else self._pipeline.view_problem()
        fresh = (problem or view) and (problem or view) != self._mount_problem  # once each
        self._mount_problem = problem or view
        if not fresh:
            return "", "", False
        if view:
            return "view", f"{self._topic} {key[0]}x{key[1]}: {view}", False
        return "mount", (f"{self._topic} {key[0]}x{key[1]}: the believed camera mount does "
                         f"not fit: {problem}; publishing no line"), True

    def frame_problem(self, width: int, height: int) -> str:
        """Return why a frame of this size cannot be measured now ('' if it can)."""
        intr = self.intrinsics
        if intr is None:
            return self.problem
        if (width, height) == (intr.width, intr.height):
            return ""
        return f"image {width}x{height} does not match CameraInfo {intr.width}x{intr.height}"


@dataclass
class Frame:
    """One frame: the line, warnings to log, the decoded image (None: no detection run)."""

    line: LineMeasurement
    warnings: list[tuple[str, str]] = field(default_factory=list)  # (kind, text)
    image: Optional[np.ndarray] = None
    order: str = ""
    measured: bool = False  # the detector ran to its end: its curve is this frame's


class FrameInput:
    """Measures image buffers with the camera of :class:`CameraInput`."""

    def __init__(self, pipeline: FeaturePipeline, camera: CameraInput, image_topic: str,
                 environ: Mapping[str, str]) -> None:
        self._pipeline = pipeline
        self._camera = camera
        self._topic = image_topic
        self._environ = environ
        self._transport = TransportHint()

    def measure(self, data: Any, width: int, height: int, step: int, encoding: str,
                is_bigendian: bool, stamp: float) -> Frame:
        """Measure one sensor_msgs/Image buffer stamped ``stamp`` [s]."""
        if self._camera.intrinsics is None:
            problem = self._camera.problem
            return Frame(LineMeasurement.none(problem), [("info", f"dropping frame: {problem}")])
        try:
            image, order = self._pipeline.decode(data, width, height, step, encoding,
                                                 is_bigendian)
        except ImageFormatError as exc:
            return Frame(LineMeasurement.none(str(exc)),
                         [(f"image:{exc.kind}", f"{self._topic}: unusable image: {exc}")])
        warnings = [("transport", self._transport.check(
            len(data), self._pipeline.settings.image_qos_reliability, self._environ))]
        reason = self._camera.frame_problem(width, height)
        if reason:
            warnings.append(("size", f"{self._topic}: {reason}"))
            return Frame(LineMeasurement.none(reason), warnings)
        try:
            line = self._pipeline.line(image, self._camera.intrinsics, stamp, order or "rgb")
        except Exception as exc:  # a detector bug must not take the node down
            warnings.append(("detect", f"detection failed: {type(exc).__name__}: {exc}"))
            line = LineMeasurement.none(f"detection failed: {exc}")
            return Frame(line, warnings)
        warnings.append(("odometry", self._pipeline.detector.odometry_problem(stamp)))
        return Frame(line, warnings, image, order, measured=True)

    def curve(self, frame: Frame) -> tuple[Features, str]:
        """Return the frame's ``curve_features`` and a warning ('' if none)."""
        curve = CurveMeasurement.none("no usable image")
        warning = ""
        if frame.measured:
            try:
                curve = self._pipeline.curve()
            except Exception as exc:  # an estimator bug must not take the node down
                warning = f"curvature failed: {type(exc).__name__}: {exc}"
        return Features.of_curve(curve), warning

    def debug_canvas(self, frame: Frame) -> Optional[np.ndarray]:
        """Return the frame with its detection drawn (bgr8), None without a detection run."""
        if frame.image is None:
            return None
        height, width = frame.image.shape[:2]
        roi = self._pipeline.detector.config.roi_in(width, height)
        return draw_detection(frame.image, frame.line, roi, frame.order or "bgr")
