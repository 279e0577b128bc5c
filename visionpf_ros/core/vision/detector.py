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
The line detector: a camera frame -> the tape's features, ground plane first.

Three stages, one job each (docs/line_detector.md):

1. ``floor_view``: the frame remapped to a metric top-down view of the floor (tables made in
   :meth:`LineDetector.prepare`, when CameraInfo or the mount changes; the downward
   undistorted camera's view is the image itself);
2. ``tape.find_tape``: the tape of unknown width in that view, ordered centre points, a
   calibrated confidence and the tracker's state (kept here, passed back, reset after
   ``continuity_timeout`` without a line or on a new camera or mount);
3. ``centreline``: (rho, theta, kappa) at the reference point, covariance, visible length and
   the distance to a visible end, in the features camera's image plane.

The direction of travel: the first frame (or after ``continuity_timeout``) within +-90 deg of
``forward_direction``; then the one closest to the previous frame's, and a line whose
direction differs from it by more than ``max_jump_theta`` is no line (also after a stop: the
last direction is kept until the timeout). No rclpy here.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..geometry.camera import CameraIntrinsics, wrap_angle
from ..geometry.mount import CameraExtrinsics
from .centreline import CurveFeatures, centreline_features
from .floor_view import FloorPlan, plan_floor
from .config import DetectorConfig, LineMeasurement
from .decoding import decode_frame
from .tape import TUNING, FloorView, TapeCurve, TapePrior, Track, find_tape

# the curve fit's window when none is configured, in image-plane units of the features camera
DEFAULT_WINDOW = 0.8


@dataclass(frozen=True)
class FloorMount:
    """The believed mount and the features camera (None: the camera itself, downward)."""

    extrinsics: CameraExtrinsics | None = None   # None: straight down at camera_height
    virtual_height: float | None = None          # None: the physical camera's features
    max_lookahead: float = 0.0                   # [m] ahead of base_link; 0 = all in view
    window: float = DEFAULT_WINDOW               # curve fit window [image-plane units]


class LineDetector:
    """Finds the tape in each frame and tracks it; see the module docstring."""

    def __init__(self, config: DetectorConfig = DetectorConfig(),
                 mount: FloorMount = FloorMount()) -> None:
        self._config = config
        self._mount = mount
        self._plan: FloorPlan | None = None
        self._plan_problem = ""
        self.last_curve: CurveFeatures | None = None
        self.last_tape: TapeCurve | None = None
        self.reset()

    # ---- configuration ---------------------------------------------------------------
    @property
    def config(self) -> DetectorConfig:
        """Return the detection parameters in use."""
        return self._config

    @config.setter
    def config(self, config: DetectorConfig) -> None:
        """Set new parameters from the next frame on (the tracking state is kept)."""
        replan = (config.camera_height, config.tape_width_m, config.roi) != (
            self._config.camera_height, self._config.tape_width_m, self._config.roi)
        self._config = config
        if replan and self._plan is not None:
            self.prepare(self._plan.intrinsics)

    @property
    def mount(self) -> FloorMount:
        """Return the believed mount."""
        return self._mount

    @mount.setter
    def mount(self, mount: FloorMount) -> None:
        """Set a new believed mount: a new view, the tracking restarts."""
        if mount != self._mount:
            self._mount = mount
            self.reset()
            if self._plan is not None:
                self.prepare(self._plan.intrinsics)

    @property
    def plan(self) -> FloorPlan | None:
        """Return the prepared floor view, None before :meth:`prepare` or when it failed."""
        return self._plan

    def reset(self) -> None:
        """Forget the tracked tape; the next frame's direction comes from forward_direction."""
        self._track: Track | None = None
        self._theta: float | None = None      # last published direction, unwrapped [rad]
        self._seen: float | None = None       # stamp of the last frame with a line [s]
        self._last_stamp: float | None = None
        self.last_curve, self.last_tape = None, None

    def prepare(self, intrinsics: CameraIntrinsics) -> str:
        """
        Build the floor view of this camera (off the image path).

        Returns '' or why the believed mount cannot be used with it (then no line).
        """
        extrinsics = self._mount.extrinsics or CameraExtrinsics(z=self._config.camera_height)
        self._plan, self._plan_problem = None, ""
        try:
            plan = plan_floor(intrinsics, extrinsics, self._mount.virtual_height,
                              self._config.tape_width_m, self._mount.max_lookahead)
        except ValueError as exc:
            self._plan_problem = str(exc)
            return self._plan_problem
        x0, y0, x1, y1 = self._config.roi_in(intrinsics.width, intrinsics.height)
        if x1 <= x0 or y1 <= y0:
            self._plan_problem = (f"the region of interest {self._config.roi} holds no pixel of "
                                  f"the {intrinsics.width}x{intrinsics.height} image")
            return self._plan_problem
        self._plan = plan.with_roi((x0, y0, x1, y1))
        self._track = None  # a track is in the old view's pixels
        return ""

    def view_problem(self) -> str:
        """Return why the prepared view cannot hold a tape of ``tape_width_m`` ('' if it can)."""
        return "" if self._plan is None else self._plan.tape_problem(self._config.tape_width_m)

    def camera_height_hint(self) -> float | None:
        """Return the camera height the tracked tape's width implies (downward camera), or None."""
        tape = self.last_tape
        if tape is None or self._mount.extrinsics is not None or not tape.width_m > 0.0:
            return None
        return self._config.camera_height * self._config.tape_width_m / tape.width_m

    # ---- frames ----------------------------------------------------------------------
    def process_image(self, data, width: int, height: int, step: int, encoding: str,
                      intrinsics: CameraIntrinsics, stamp: float | None = None,
                      is_bigendian: bool = False) -> LineMeasurement:
        """Decode a sensor_msgs/Image-like buffer and :meth:`process` it (ImageFormatError)."""
        image, order = decode_frame(data, width, height, step, encoding, is_bigendian,
                                    self._config.color_channel)
        return self.process(image, intrinsics, stamp, order or "rgb")

    def process(self, image: np.ndarray, intrinsics: CameraIntrinsics,
                stamp: float | None = None, channel_order: str = "rgb") -> LineMeasurement:
        """Measure the tape in a decoded frame (8-bit grey, or colour in ``channel_order``)."""
        if image.dtype != np.uint8 or not (image.ndim == 2
                                           or (image.ndim == 3 and image.shape[2] == 3)):
            raise ValueError("expected an 8-bit single-channel or 3-channel image, "
                             f"got {image.dtype} {image.shape}")
        if image.shape[:2] != (intrinsics.height, intrinsics.width):
            raise ValueError(f"image {image.shape[1]}x{image.shape[0]} does not match the "
                             f"camera {intrinsics.width}x{intrinsics.height}")
        if channel_order not in ("rgb", "bgr"):
            raise ValueError(f"channel_order must be 'rgb' or 'bgr', got {channel_order!r}")
        if self._plan is None or self._plan.intrinsics != intrinsics:
            if self.prepare(intrinsics):
                return self._none(self._plan_problem)
        self._continuity(stamp)
        if image.ndim == 3 and channel_order == "rgb":
            image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
        plan = self._plan
        cfg = self._config
        width_m = (cfg.tape_width_px * plan.metres_per_px if cfg.tape_width_px > 0.0
                   else cfg.tape_width_m)
        prior = TapePrior(width_m, cfg.polarity, cfg.color_channel)
        reference = cfg.forward_direction if self._theta is None else self._theta
        # min_confidence is the one gate: the finder reports what reaches it
        tuning = dataclasses.replace(TUNING, accept=cfg.min_confidence)
        tape, track, reason = find_tape(plan.view(image), prior, self._track, tuning,
                                        wrap_angle(reference))
        self._track = track
        if tape is None:
            return self._none(reason or "no tape")
        if tape.confidence < cfg.min_confidence:
            return self._none(f"confidence {tape.confidence:.2f} < min_confidence "
                              f"{cfg.min_confidence:g}", tape)
        line, curve, why = self._features(tape, reference)
        if line is None:
            self._track = None
            return self._none(why, tape)
        # the direction of travel: the tangent at the reference point
        self._theta = reference + wrap_angle(curve.theta - reference)
        if stamp is not None:
            self._seen = stamp
        self.last_curve, self.last_tape = curve, tape
        theta = (reference + wrap_angle(line.theta - reference) if cfg.unwrap_theta
                 else line.theta)
        return LineMeasurement(True, line.rho, theta, float(tape.confidence),
                               endpoints_px=_endpoints(plan, tape.points_m),
                               support_px=line.visible_length_m / plan.metres_per_px,
                               polarity=tape.polarity, channel=tape.channel,
                               width_px=tape.width_m / plan.metres_per_px,
                               inliers=len(tape.points_m), features=tuple(tape.evidence),
                               tracked=reason == "tracked")

    def _features(self, tape: TapeCurve, reference: float
                  ) -> tuple[CurveFeatures | None, CurveFeatures | None, str]:
        """Return the line and curve features (the same tangent at the reference), or why not."""
        cfg, plan = self._config, self._plan
        points = np.asarray(tape.points_m, float)
        ends = tape.ends_in_view

        def fit(window: float, bend: bool) -> CurveFeatures | None:
            return centreline_features(points, plan.gamma, tape.width_m, ends, window,
                                       plan.metres_per_px, bend)

        line = fit(math.inf, False)
        if line is not None and abs(wrap_angle(line.theta - reference)) > 0.5 * math.pi:
            # (the whole tape's direction decides: a short window's could be across it)
            # travelled the other way: the end in view is then the tape's start behind
            points, ends = points[::-1], False
            line = fit(math.inf, False)
        if line is None:
            return None, None, "degenerate tape"
        length_m = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
        if cfg.min_length_px > 0.0 and length_m < cfg.min_length_px * plan.metres_per_px:
            return None, None, f"tape {length_m:.3f} m long, shorter than min_length_px"
        curve = fit(self._mount.window / plan.gamma, True) or line
        # both topics give the tangent at the reference point: a bend's, or where the window
        # shows none, the straight line of the whole tape (more points, the same line)
        if curve.kappa == 0.0:
            curve = line
        line = curve
        jump = abs(wrap_angle(curve.theta - reference))
        if self._theta is not None and jump > cfg.max_jump_theta:
            return None, None, (f"direction jumps {math.degrees(jump):.0f} deg from the tracked "
                                f"one (max_jump_theta {cfg.max_jump_theta:g} rad)")
        return line, curve, ""

    def _continuity(self, stamp: float | None) -> None:
        if stamp is None:
            return
        if self._last_stamp is not None and stamp < self._last_stamp:
            self.reset()
        elif self._seen is not None and stamp - self._seen > self._config.continuity_timeout:
            self._track, self._theta, self._seen = None, None, None
        self._last_stamp = stamp

    def _none(self, reason: str, tape: TapeCurve | None = None) -> LineMeasurement:
        self.last_curve = None
        self.last_tape = tape
        if tape is None:
            return LineMeasurement.none(reason)
        return LineMeasurement.none(reason, confidence=0.0, polarity=tape.polarity,
                                    channel=tape.channel, features=tuple(tape.evidence))


def _endpoints(plan: FloorPlan, points_m: np.ndarray
               ) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Return the tape's first and last centre points in camera pixels (identity view only)."""
    if plan.maps is not None:
        return None
    x0, y0 = plan.crop[:2] if plan.crop is not None else (0, 0)
    view = FloorView(plan.valid, plan.valid, plan.metres_per_px, plan.origin_m)
    uv = view.to_pixels(np.asarray(points_m, float)[[0, -1]]) + [x0, y0]
    return (float(uv[0, 0]), float(uv[0, 1])), (float(uv[1, 0]), float(uv[1, 1]))
