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

Four stages, one job each (docs/line_detector.md):

1. ``floor_view``: the frame remapped to a metric top-down view of the floor (tables made in
   :meth:`LineDetector.prepare`, when CameraInfo or the mount changes; the downward
   undistorted camera's view is the image itself);
2. ``tape.find_tape``: the tape of unknown width in that view, ordered centre points, a
   calibrated confidence and the tracker's state (kept here, passed back, reset after
   ``continuity_timeout`` without a line or on a new camera or mount);
3. the tape's end and centre read in the view: the end along the centre line past the
   finder's last point (``_end_ahead``), each centre point re-measured between the tape's
   edges (``_recentred``);
4. ``centreline``: (rho, theta, kappa) at the reference point, covariance, visible length and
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
from .config import DETECTOR_PARAMETERS, DetectorConfig, LineMeasurement
from .decoding import decode_frame
from .tape_memory import TapeMemory
from .tape import TUNING, FloorView, TapeCurve, TapePrior, Track, Tuning, find_tape
from .tape.evidence import reported_confidence, reported_model
from .tape.ridges import channel_image, median_rows

# the curve fit window's radius (curvature_window: the tape within it on either side of the
# reference point) when none is configured, in image-plane units of the features camera
DEFAULT_WINDOW = 0.4
# the tape's end ahead, read along its centre past the last centre point: up to this many tape
# widths on (the finder's last station can fall short of a real end by several widths; tape
# still there that far on goes on, out of view or out of the tracked strip), across the middle
# END_CORE_WIDTHS of the tape, against the floor END_SIDE_WIDTHS from its centre
END_SEARCH_WIDTHS = 8.0
END_SEARCH_M = 0.25         # and at least this far [m]: a thin tape's gap (a doorway) is no end
END_GAP_RESUME_WIDTHS = 2.0  # tape again for this many widths past a gap: the tape goes on
END_CURL_POINTS = 4
END_CORE_WIDTHS = 0.6
END_SIDE_WIDTHS = 1.5
# each centre point re-measured across the tape, from END_SIDE_WIDTHS on either side: the
# middle between its edges (where the grey level is half way from the floor's to the tape's);
# the finder's low-order curve is off by a few mm on a bend (a quarter turn in view)
CENTRE_STEP_PX = 0.25
END_MIN_CONTRAST = 2.5  # tape against floor [noise sigmas] to read the end; else the finder's
END_FLOOR_WIDTHS = 2.0  # the floor beside the centre, averaged this far along either side
_CORE_STEPS = np.linspace(-0.5, 0.5, 5)   # across the tape's core [core widths]
_CORE_STEPS.flags.writeable = False
# no tape in view, remembered tape (odometry memory) ahead of the reference point for this many
# widths: its features are published (the tape gone out of a forward camera's view on a bend)
RECALL_AHEAD_WIDTHS = 2.0
ODOMETRY_WAIT_S = 1.0   # frames without odometry for this long (stamps): say it once in a while


@dataclass(frozen=True)
class FloorMount:
    """The believed mount and the features camera (None: the camera itself, downward)."""

    extrinsics: CameraExtrinsics | None = None   # None: straight down at camera_height
    virtual_height: float | None = None          # None: the physical camera's features
    max_lookahead: float = 0.0                   # [m] ahead of base_link; 0 = all in view
    window: float = DEFAULT_WINDOW               # fit window radius [image-plane units]
    memory: float = 0.0                          # [m] tape kept behind the view by odometry


def width_told(config: DetectorConfig) -> bool:
    """
    Return whether the tape's width was told, not left at its default.

    Told: ``tape_width_px`` set, or ``tape_width_m`` other than its parameter's default (a
    default is no measure of this tape: it orders the search, it is no width evidence).
    """
    return config.tape_width_px > 0.0 or \
        config.tape_width_m != DETECTOR_PARAMETERS.defaults()["tape_width_m"]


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
        self._memory = TapeMemory(mount.memory if mount.extrinsics is not None else 0.0)
        self._made_tuning: tuple | None = None   # (the TUNING, the gate, the finder's tuning)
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
            self._memory = TapeMemory(mount.memory if mount.extrinsics is not None else 0.0)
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
        self._stamp: float | None = None      # this frame's
        self._first_stamp: float | None = None  # the first frame's since the reset
        self.last_curve, self.last_tape = None, None
        self._memory.reset()

    def odometry_problem(self, stamp: float | None) -> str:
        """Return why the tape memory has no motion at ``stamp`` ('' if it has, or is off)."""
        if self._memory.length <= 0.0 or stamp is None:
            return ""
        last = self._memory.odometry.last_stamp
        if self._first_stamp is None:
            self._first_stamp = stamp
        if stamp - (self._first_stamp if last is None else last) <= ODOMETRY_WAIT_S:
            return ""
        return ("no odometry " + ("yet" if last is None else f"for {stamp - last:.1f} s") +
                ": a tilted mount's features are extrapolated from the view (odometry_memory "
                "carries the tape seen before under the robot with nav_msgs/Odometry on odom)")

    def on_odometry(self, stamp: float, v: float, w: float) -> None:
        """Take the robot's twist (forward speed, yaw rate) at ``stamp`` (the tape memory's)."""
        self._memory.odometry.add(stamp, v, w)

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
        self._stamp = stamp
        if image.ndim == 3 and channel_order == "rgb":
            image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
        plan = self._plan
        cfg = self._config
        width_m = (cfg.tape_width_px * plan.metres_per_px if cfg.tape_width_px > 0.0
                   else cfg.tape_width_m)
        # a told mount makes the view metric: a tape's width in metres is then measured
        prior = TapePrior(width_m, cfg.polarity, cfg.color_channel, width_told(cfg),
                          self._mount.extrinsics is not None)
        reference = cfg.forward_direction if self._theta is None else self._theta
        tuning = self._tuning(cfg.min_confidence)
        view = plan.view(image)
        tape, track, reason = find_tape(view, prior, self._track, tuning, wrap_angle(reference))
        self._track = track
        if tape is None or tape.confidence < cfg.min_confidence:
            why = (reason or "no tape") if tape is None else (
                f"confidence {tape.confidence:.2f} < min_confidence {cfg.min_confidence:g}")
            remembered, line, curve = self._recalled(reference)  # the tape seen before
            if remembered is None:
                return self._none(why, tape)
            tape, reason = remembered, "remembered"
        else:
            line, curve, why = self._features(tape, reference, view)
            if line is not None:   # the probability that the line is right, on this mount
                tape = dataclasses.replace(tape, confidence=self._reported(tape, curve, tuning))
            if line is not None and tape.confidence < cfg.min_confidence:
                sd = math.degrees(math.sqrt(max(curve.covariance[1, 1], 0.0)))
                line, why = None, (f"confidence {tape.confidence:.2f} (direction sd {sd:.1f} "
                                   f"deg) < min_confidence {cfg.min_confidence:g}")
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

    def _reported(self, tape: TapeCurve, curve: CurveFeatures, tuning) -> float:
        """Return the probability that the line is right: the finder's score and its features'."""
        return reported_confidence(tape.confidence, math.sqrt(max(curve.covariance[1, 1], 0.0)),
                                   self._mount.virtual_height is not None,
                                   reported_model(tuning.confidence_file), tuning)

    def _tuning(self, accept: float) -> Tuning:
        """Return the finder's tuning with the gate ``accept``, made once (not every frame)."""
        # min_confidence is the one gate: the finder reports what reaches it
        made = self._made_tuning
        if made is None or made[0] is not TUNING or made[1] != accept:
            made = self._made_tuning = (TUNING, accept, dataclasses.replace(TUNING, accept=accept))
        return made[2]

    def _features(self, tape: TapeCurve, reference: float, view: FloorView
                  ) -> tuple[CurveFeatures | None, CurveFeatures | None, str]:
        """Return the line and curve features (the same tangent at the reference), or why not."""
        cfg, plan = self._config, self._plan
        points = np.asarray(tape.points_m, float)
        ends, beyond = tape.ends_in_view, 0.0

        def fit(window: float, bend: bool, near: bool = False) -> CurveFeatures | None:
            return centreline_features(points, plan.gamma, tape.width_m, ends, window,
                                       plan.metres_per_px, bend, beyond, near)

        line = fit(math.inf, False)
        if line is not None and abs(wrap_angle(line.theta - reference)) > 0.5 * math.pi:
            # (the whole tape's direction decides: a short window's could be across it)
            # travelled the other way: the finder's end is then the tape's start behind
            points, ends = points[::-1], False
            line = fit(math.inf, False)
        if line is None:
            return None, None, "degenerate tape"
        grey = channel_image(view.image, tape.channel)   # both read the tape's channel
        ends, beyond = _end_ahead(view, grey, tape, points, ends)
        points = _recentred(view, grey, tape, points)
        length_m = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
        points = self._memory.behind(self._stamp, points, tape.width_m,  # seen, now under us
                                     beyond if ends else None)
        if cfg.min_length_px > 0.0 and length_m < cfg.min_length_px * plan.metres_per_px:
            return None, None, f"tape {length_m:.3f} m long, shorter than min_length_px"
        # a reference point out of view: along the near part's circle if one circle misfits
        curve = fit(2.0 * self._mount.window / plan.gamma, True, near=True)
        # both topics give the tangent at the reference point: a bend's, or where the window
        # shows none, the straight line of the window; of the whole tape (more points, the
        # same line; on the re-measured points, the end read) only when it shows no bend
        # either (a bend ahead would tilt that line); fitted only then
        if curve is None or (curve.kappa == 0.0 and fit(math.inf, True).kappa == 0.0):
            curve = fit(math.inf, False) or line
        line = curve
        jump = abs(wrap_angle(curve.theta - reference))
        if self._theta is not None and jump > cfg.max_jump_theta:
            return None, None, (f"direction jumps {math.degrees(jump):.0f} deg from the tracked "
                                f"one (max_jump_theta {cfg.max_jump_theta:g} rad)")
        return line, curve, ""

    def _recalled(self, reference: float) -> tuple[TapeCurve | None, CurveFeatures | None,
                                                   CurveFeatures | None]:
        """Return the remembered tape and its features when none is in view (or Nones)."""
        last = self.last_tape
        points, end = self._memory.recall(self._stamp) if last else (np.empty((0, 2)), None)
        if len(points) < 4:
            return None, None, None
        plan = self._plan
        curve = centreline_features(points, plan.gamma, last.width_m, end is not None,
                                    2.0 * self._mount.window / plan.gamma, plan.metres_per_px,
                                    end_beyond_m=end or 0.0)
        # coast while enough remembered tape lies ahead of the reference point, or to its end
        ahead = curve is not None and (end is not None or curve.visible_length_m
                                       >= RECALL_AHEAD_WIDTHS * last.width_m)
        if not ahead or abs(
                wrap_angle(curve.theta - reference)) > self._config.max_jump_theta:
            self._memory.forget()
            return None, None, None
        tape = dataclasses.replace(last, points_m=points, ends_in_view=end is not None)
        return tape, curve, curve

    def _continuity(self, stamp: float | None) -> None:
        if stamp is None:
            return
        if self._last_stamp is not None and stamp < self._last_stamp:
            self.reset()
        elif self._seen is not None and stamp - self._seen > self._config.continuity_timeout:
            self._track, self._theta, self._seen = None, None, None
            self._memory.forget()
        self._last_stamp = stamp

    def _none(self, reason: str, tape: TapeCurve | None = None) -> LineMeasurement:
        self.last_curve = None
        self.last_tape = tape
        if tape is None:
            return LineMeasurement.none(reason)
        return LineMeasurement.none(reason, confidence=0.0, polarity=tape.polarity,
                                    channel=tape.channel, features=tuple(tape.evidence))


def _recentred(view: FloorView, image: np.ndarray, tape: TapeCurve,
               points_m: np.ndarray) -> np.ndarray:
    """
    Return the centre points moved to the middle between the tape's edges (CENTRE_STEP_PX).

    ``image`` is the view's channel of the tape (float32).
    """
    mpx = view.metres_per_px
    width = tape.width_m / mpx
    uv = view.to_pixels(points_m)
    if len(uv) < 3 or not width > 0.0:
        return points_m
    tangent = np.gradient(uv, axis=0)
    tangent /= np.maximum(np.hypot(*tangent.T), 1e-9)[:, None]
    normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    reach = END_SIDE_WIDTHS * width
    offsets = np.arange(-reach, reach + CENTRE_STEP_PX, CENTRE_STEP_PX)
    across = uv[:, None, :] + offsets[None, :, None] * normal[:, None, :]
    h, w = view.valid.shape
    u, v = np.rint(across[..., 0]).astype(int), np.rint(across[..., 1]).astype(int)
    seen = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    seen &= view.valid[np.minimum(np.maximum(v, 0), h - 1), np.minimum(np.maximum(u, 0), w - 1)]
    grey = cv2.remap(image, across[..., 0].astype(np.float32), across[..., 1].astype(np.float32),
                     cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    outside = np.abs(offsets) >= 0.9 * reach
    floor = median_rows(grey[:, outside])
    core = np.abs(offsets) <= 0.25 * width
    contrast = median_rows(grey[:, core]) - floor
    noise = 1.4826 * median_rows(np.abs(grey[:, outside] - floor[:, None])) + 1.0
    share = (grey - floor[:, None]) / np.where(contrast == 0.0, 1.0, contrast)[:, None]
    mid = len(offsets) // 2
    moved = uv.copy()
    rows = np.flatnonzero(seen.all(axis=1) & (np.abs(contrast) >= END_MIN_CONTRAST * noise))
    on = share[rows] > 0.5
    # on the tape at the centre, and an edge within reach on either side
    edged = on[:, mid] & ~on[:, :mid + 1].all(axis=1) & ~on[:, mid:].all(axis=1)
    rows, on = rows[edged], on[edged]
    left = mid - np.argmin(on[:, mid::-1], axis=1)         # the first off sample either side
    right = mid + np.argmin(on[:, mid:], axis=1)
    lo, lo_in = share[rows, left], share[rows, left + 1]
    hi_in, hi = share[rows, right - 1], share[rows, right]
    a = offsets[left] + (0.5 - lo) / np.maximum(lo_in - lo, 1e-9) * CENTRE_STEP_PX
    b = offsets[right - 1] + (hi_in - 0.5) / np.maximum(hi_in - hi, 1e-9) * CENTRE_STEP_PX
    own = np.abs(b - a - width) <= 0.5 * width            # the tape's own edges
    rows = rows[own]
    moved[rows] = uv[rows] + (0.5 * (a + b))[own, None] * normal[rows]
    return view.to_floor(moved)


def _end_ahead(view: FloorView, image: np.ndarray, tape: TapeCurve, points_m: np.ndarray,
               ends: bool) -> tuple[bool, float]:
    """
    Return whether the tape ends ahead in view and how far [m] past its last point it does.

    Read along the centre line (ordered along travel; on past its last point along its last
    direction) from its point nearest the reference: the end is where the centre's grey level
    crosses half way from the tape's to the floor's beside it (before the last point too: the
    finder's curve can run on past an end). Tape up to the view's edge, or on for
    ``END_SEARCH_WIDTHS`` past the last point, has no end in view. Too little contrast to
    tell: the finder's ``ends`` and no correction. Negative: the end is before the last point.
    ``image`` is the view's channel of the tape (float32).
    """
    mpx = view.metres_per_px
    width = tape.width_m / mpx
    uv = view.to_pixels(points_m)
    steps = np.hypot(*np.diff(uv, axis=0).T)
    arc = np.concatenate(([0.0], np.cumsum(steps)))
    if not (width > 0.0 and arc[-1] > 0.0 and steps[-1] > 0.0):
        return ends, 0.0
    start = arc[int(np.argmin(np.hypot(*points_m.T)))]
    lo = max(start - 2.0 * width, 0.0)             # the tape and the floor are read from here
    reach = max(END_SEARCH_WIDTHS * width, END_SEARCH_M / mpx)
    k = np.arange(lo, arc[-1] + reach, 1.0)                          # px of arc
    centre = np.column_stack([np.interp(k, arc, uv[:, i]) for i in (0, 1)])
    tangent = np.column_stack([np.interp(k, arc[1:], np.diff(uv[:, i]) / steps)
                               for i in (0, 1)])
    tangent /= np.maximum(np.hypot(*tangent.T), 1e-9)[:, None]
    # past the last point: on along the curve's last direction and curvature (the heading's
    # change over its last END_CURL_POINTS points)
    past = k > arc[-1]
    back = max(len(uv) - 1 - END_CURL_POINTS, 0)
    heading = np.unwrap(np.arctan2(*np.diff(uv, axis=0)[:, ::-1].T))
    curl = (heading[-1] - heading[back]) / max(arc[-1] - arc[back + 1], 1e-9) \
        if back < len(heading) - 1 else 0.0
    d = k[past] - arc[-1]
    phi = heading[-1] + curl * d
    if abs(curl) > 1e-9:
        centre[past] = uv[-1] + np.column_stack((np.sin(phi) - math.sin(heading[-1]),
                                                 math.cos(heading[-1]) - np.cos(phi))) / curl
    else:
        centre[past] = uv[-1] + d[:, None] * [math.cos(heading[-1]), math.sin(heading[-1])]
    tangent[past] = np.column_stack((np.cos(phi), np.sin(phi)))
    normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    across = _CORE_STEPS * END_CORE_WIDTHS * width
    core = centre[:, None, :] + across[None, :, None] * normal[:, None, :]
    first = k <= lo + 2.0 * width
    sides = (centre[first, None, :] + np.array([-1.0, 1.0])[None, :, None]
             * END_SIDE_WIDTHS * width * normal[first, None, :])
    h, w = view.valid.shape

    def inside(p: np.ndarray) -> np.ndarray:
        u, v = np.rint(p[..., 0]).astype(int), np.rint(p[..., 1]).astype(int)
        ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
        return ok & view.valid[np.minimum(np.maximum(v, 0), h - 1),
                               np.minimum(np.maximum(u, 0), w - 1)]

    def grey(p: np.ndarray) -> np.ndarray:
        return cv2.remap(image, p[..., 0].astype(np.float32), p[..., 1].astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    seen = inside(core).all(axis=1)
    if not (seen[first].all() and inside(sides).all()):
        return ends, 0.0
    level = grey(core).mean(axis=1)
    floor = grey(sides)
    floor_level = float(median_rows(floor.reshape(-1)))
    contrast = float(median_rows(level[first])) - floor_level
    noise = 1.4826 * float(median_rows(np.abs(floor - floor_level).reshape(-1))) + 1.0
    if abs(contrast) < END_MIN_CONTRAST * noise:
        return ends, 0.0
    # the floor beside the centre (both sides in view, averaged END_FLOOR_WIDTHS along either
    # way) where it differs from the floor at the start by more than its noise allows: a
    # shadow or a lighting gradient past the end is no tape
    beside = (centre[:, None, :] + np.array([-1.0, 1.0])[None, :, None]
              * END_SIDE_WIDTHS * width * normal[:, None, :])
    local = np.where(inside(beside).all(axis=1), grey(beside).mean(axis=1), floor_level)
    span = max(int(round(END_FLOOR_WIDTHS * width)), 1)
    # np.pad(local, span, mode="edge") by its edge values (its wrapper costs more than this)
    padded = np.concatenate((np.full(span, local[0]), local, np.full(span, local[-1])))
    local = np.convolve(padded, np.ones(2 * span + 1) / (2 * span + 1), "valid")
    local = np.where(np.abs(local - floor_level) > END_MIN_CONTRAST * noise, local, floor_level)
    share = (level - local) / contrast              # 1 on the tape, 0 on the floor
    on = share > 0.5
    # from the reference on: off the tape for two samples in a row (a dark speck of floor is
    # no tape, nor a bright one a gap), or out of view
    walk = np.flatnonzero(k >= start)
    walk = walk[:-1]
    off = walk[(~on[walk] & ~on[walk + 1]) | ~seen[walk]]
    if off.size == 0 or off[0] == walk[0]:
        return (False, 0.0) if off.size == 0 else (ends, 0.0)
    i = int(off[0])
    if not seen[i]:
        return False, 0.0                          # on tape to the view's edge
    resumed = on[i:] & seen[i:]
    run = max(int(round(END_GAP_RESUME_WIDTHS * width)), 2)
    if resumed.size >= run and np.convolve(resumed, np.ones(run), "valid").max() >= run:
        return False, 0.0                          # a gap in the tape (a doorway), no end
    a, b = share[i - 1], share[i]
    crossing = k[i - 1] + (a - 0.5) / max(a - b, 1e-9)
    return True, float((crossing - arc[-1]) * mpx)


def _endpoints(plan: FloorPlan, points_m: np.ndarray
               ) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Return the tape's first and last centre points in camera pixels (identity view only)."""
    if plan.maps is not None:
        return None
    x0, y0 = plan.crop[:2] if plan.crop is not None else (0, 0)
    view = FloorView(plan.valid, plan.valid, plan.metres_per_px, plan.origin_m)
    uv = view.to_pixels(np.asarray(points_m, float)[[0, -1]]) + [x0, y0]
    return (float(uv[0, 0]), float(uv[0, 1])), (float(uv[1, 0]), float(uv[1, 1]))
