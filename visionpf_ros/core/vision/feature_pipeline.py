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

One :class:`FeaturePipeline` holds the :class:`~.detector.LineDetector` the ``line_detector``
node runs, built from its parameters (``settings.NODE_PARAMETERS``), and turns its result into
the node's three outputs: the line, the curve (``curvature_enabled``) and the tape's visible
end. The node wraps them in messages; the sweep's ``core`` fidelity (``sim_node/closed_loop.py``)
calls it directly, so both read a frame the same way.
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry.camera import CameraIntrinsics
from .config import CurveMeasurement, LineMeasurement
from .decoding import decode_frame
from .detector import FloorMount, LineDetector
from .settings import NODE_PARAMETERS, NodeSettings, LineDetectorSettings
from .tape_path import detected_path

__all__ = ["FeaturePipeline", "NODE_PARAMETERS", "NodeSettings", "floor_mount"]


def floor_mount(settings: NodeSettings) -> FloorMount:
    """Return the detector's mount: the believed one with ground_projection, else down."""
    mount, window = settings.mount, settings.curve.window
    if not mount.enabled:
        return FloorMount(window=window)
    return FloorMount(mount.extrinsics, mount.virtual_height, mount.max_lookahead, window,
                      mount.memory)


class FeaturePipeline:
    """The line, the curve and the tape's end of each frame, from one detector."""

    def __init__(self, settings: NodeSettings) -> None:
        self._settings = settings
        # said once, at start: what an old parameter file sets to no effect
        self.notice = (f"{', '.join(settings.retired)}: retired with the legacy detectors, "
                       "no effect (delete them; docs/line_detector.md)"
                       if settings.retired else "")
        self.detector = LineDetector(settings.line.detector, floor_mount(settings))

    @property
    def settings(self) -> LineDetectorSettings:
        """Return the detection parameters and how the node reads images."""
        return self._settings.line

    @property
    def curvature(self):
        """Return the curve output's settings (``enabled``, ``window``)."""
        return self._settings.curve

    def reconfigure(self, settings: NodeSettings, changed: frozenset[str]) -> None:
        """Apply new parameters from the next frame on (the tracking state is kept)."""
        self._settings = settings
        self.detector.config = settings.line.detector
        self.detector.mount = floor_mount(settings)
        if "forward_direction" in changed:
            self.reset()  # a new reference direction applies from the next frame

    def reset(self) -> None:
        """Forget the tracked tape (stamps restarted, a new reference direction)."""
        self.detector.reset()

    def prepare(self, intrinsics: CameraIntrinsics) -> str:
        """
        Do the per-camera work when a CameraInfo arrives or changes, off the image path.

        Returns '' or why the believed mount does not fit this camera (then no line).
        """
        mount = self._settings.mount
        if mount.image_width and (mount.image_width, mount.image_height) != (intrinsics.width,
                                                                             intrinsics.height):
            return (f"the believed mount is for {mount.image_width}x{mount.image_height} "
                    f"images, CameraInfo says {intrinsics.width}x{intrinsics.height}")
        return self.detector.prepare(intrinsics)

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
        return self.detector.process(image, intrinsics, stamp, channel_order)

    @property
    def uses_odometry(self) -> bool:
        """Return True when odometry carries the tape seen before (``odometry_memory``)."""
        mount = self._settings.mount
        return mount.enabled and mount.memory > 0.0

    def on_odometry(self, stamp: float, v: float, w: float) -> None:
        """Take an odometry twist (forward speed [m/s], yaw rate [rad/s]) stamped ``stamp``."""
        self.detector.on_odometry(stamp, v, w)

    def camera_height_hint(self) -> float | None:
        """Return the camera height the tracked tape implies (downward camera only), or None."""
        return self.detector.camera_height_hint()

    def view_problem(self) -> str:
        """Return why the camera's floor view cannot hold the configured tape ('' if it can)."""
        return self.detector.view_problem()

    def curve(self) -> CurveMeasurement:
        """Return the last frame's curve_features measurement, from the same centreline fit."""
        curve, tape = self.detector.last_curve, self.detector.last_tape
        if curve is None:
            return CurveMeasurement.none("no line")
        if curve.end_distance_m < tape.width_m:
            return CurveMeasurement.none("the tape ends before the reference point",
                                         path_end=True)
        return CurveMeasurement(True, curve.rho, curve.theta, curve.kappa,
                                float(tape.confidence), curve.covariance,
                                support=len(tape.points_m))

    def tape_end(self) -> tuple[float, float]:
        """Return (arc length to the visible end or inf, visible length ahead); NaN: no tape."""
        curve = self.detector.last_curve
        if curve is None:
            return math.nan, 0.0
        return curve.end_distance_m, curve.visible_length_m

    def tape_path(self) -> np.ndarray:
        """Return the tape in view as (N, 3) x, y, yaw in base_link (tape_path.py); empty: none."""
        return detected_path(self.detector, self._settings.mount.extrinsics)
