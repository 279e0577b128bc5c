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

"""The tape line of a frame: the search over hypotheses and widths, tracking between frames."""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Callable, Sequence

import cv2
import numpy as np

from ...geometry.camera import CameraIntrinsics, features_from_points, wrap_angle
from .camera_plan import (CameraPlan, to_distorted, to_undistorted, undistorted_pixels,
                          undistortion_table)
from .candidates import fit_candidates, same_tape
from .channels import FrameImages
from .config import DetectorConfig, LineMeasurement
from .decoding import decode_frame
from .evidence import CALIBRATION, measure_evidence, CALIBRATION_FEATURES, has_parallel_twin
from .numeric import (chord_length, median_1d, minus_point, straight_fit, support_and_extent,
                      weighted_axis)
from .search import (BesideLine, Candidate, FoundLine, HypothesisFront, GOOD_ENOUGH, Hypothesis,
                     on_line, DetectionPass, PassSearch)


_LEVELS = np.arange(256, dtype=np.float64)   # grey levels of a histogram's bins
_QUARTILES = np.array([0.25, 0.5, 0.75])
# colour frames: the chroma hypotheses are ranked by their cheap stages, the best few finished
_SCREENED = ("chroma1", "chroma2")
_SCREENED_KEEP = 2
_RUNNERS_UP = 2          # candidates after the choices, finished per frame (longest first)
_AUTO_WIDTH_LEVELS = 4.0  # auto downsample: the tape stays >= this many processing pixels wide
_MIN_PROCESSING_SIDE = 240  # ... or the image's shorter side this many, the tape >= 2
# tape_width_search: widths tried within this factor of the expected one, when the measured width
# is at least _WIDTH_OFF away from the pass's; plans for other widths in 1/_WIDTH_BUCKETS octaves
_WIDTH_RANGE = 3.0
_WIDTH_OFF = 1.35
_WIDTH_MIN_CONFIDENCE = 0.75  # a second look at the frame: its line must be more convincing
_WIDTH_BUCKETS = 16
_WIDTH_STEP = 1.0 / 16.0  # half a cross-section sample (w / 8): the width measurement's resolution
# a second look during the first pass: only at a line whose sections' contrast-to-noise is at
# least e^this (~4.5); a fainter one waits for the end of the pass, like any other
_EARLY_LOG_CNR = 1.5
_LOG_CNR = CALIBRATION_FEATURES.index("log_cnr")
# colour projection: a line narrower than this x the width is no tape (the sections' core, 5
# samples of w / 8, is the narrowest they measure)
_PROJECTION_MIN_WIDTH = 0.66
# a new line narrower than this x the expected width may be floor structure beside a wider tape
# that the flattening square hid: the rung is searched too, for a tape _WIDER x as wide
_WIDER_TRIGGER = 0.9
_WIDER = 2.0
_WIDER_CHROMA_BELOW = GOOD_ENOUGH   # ... with the chroma hypotheses after a line less sure
_WIDE_RUNG = 3.0         # no line within _WIDTH_RANGE: the search again from this x the width
# a new line that ends inside the image (coverage below this) may be a branch or a crossing
# tape: a line this much longer, among those examined or nearly so, is preferred
_PARTIAL_COVERAGE = 0.75
_LONGER = 1.25
# a reported line whose pixel fit leaves its direction this uncertain (one standard error) is
# re-fitted through the tape's centres in full-resolution cross-sections
_PRECISE_ABOVE = math.radians(0.1)
_PRECISE_SECTIONS = 32
_PRECISE_MIN_SECTIONS = 6
_PRECISE_GAIN = 2.0       # ... if the centres make it at least this many times as certain


class LineDetector:
    """Detects the dominant tape line and tracks its direction of travel frame to frame."""

    def __init__(self, config: DetectorConfig = DetectorConfig()) -> None:
        self._config = config
        self._plan: CameraPlan | None = None
        self._intrinsics: CameraIntrinsics | None = None
        self._luts: dict[tuple, np.ndarray] = {}
        self._width_plans: dict[int, CameraPlan] = {}  # tape_width_search: per width bucket
        self._line_kernels: list[np.ndarray] | None = None
        self._camera_key: tuple | None = None     # the camera the tracked line was seen by
        # calibration (bench): called with (centre, direction [undistorted px], features) of every
        # line examined
        self.evidence_hook = None
        self.reset()

    @property
    def config(self) -> DetectorConfig:
        return self._config

    @config.setter
    def config(self, config: DetectorConfig) -> None:
        """Set new parameters, used from the next frame on; the tracking state is kept."""
        self._config = config
        self._plan = None
        if self._intrinsics is not None:
            self.prepare(self._intrinsics)  # the per-camera work stays off the image path

    def camera_height_hint(self) -> float | None:
        """
        Return the camera height [m] that the tracked tape's width implies, or None.

        Only while a tape found by the width search (at another width than ``tape_width_m``
        and ``camera_height`` give) is tracked, and with the width in metres: the height at which
        a tape of ``tape_width_m`` looks as wide (the width in pixels goes as 1 / height).
        """
        plan, learned = self._plan, self._learned_width
        if learned is None or plan is None or self._config.tape_width_px > 0.0:
            return None
        return self._config.camera_height * plan.width_px / learned

    def reset(self) -> None:
        """
        Forget the previous line and its contrast channel.

        The next frame uses forward_direction.
        """
        self._prev_theta: float | None = None   # unwrapped [rad]
        self._prev_rho: float | None = None
        self._prev_stamp: float | None = None    # of the last frame with a line [s]
        self._last_stamp: float | None = None
        self._hyp: Hypothesis | None = None     # channel / polarity of the tracked tape
        self._learned_width: float | None = None  # tape_width_search: the tracked tape's [px]

    def prepare(self, intrinsics: CameraIntrinsics) -> None:
        """
        Per-camera work: tape width in pixels, processing scale, kernels, undistortion table.

        Call it when a CameraInfo arrives or changes; :meth:`process` calls it for a camera it
        has not seen (then the first frame pays for it). Another camera starts a new track: the
        previous line, seen through other optics, is no prior for its frames.
        """
        key = (intrinsics.width, intrinsics.height, intrinsics.fx, intrinsics.fy, intrinsics.cx,
               intrinsics.cy,
               tuple(intrinsics.distortion))
        if self._plan is not None and self._plan.key == key:
            return
        if self._camera_key is not None and self._camera_key != key:
            self.reset()
        self._camera_key = key
        previous = self._plan
        width = self._config.tape_width_in_pixels(intrinsics)
        self._plan = self._make_plan(intrinsics, key, width)
        self._intrinsics = intrinsics
        self._width_plans = {}
        if previous is None or previous.width_px != self._plan.width_px:
            self._learned_width = None

    def _make_plan(self, intrinsics: CameraIntrinsics, key: tuple, width: float,
                   base: CameraPlan | None = None) -> CameraPlan:
        """
        Plan for an expected tape width of ``width`` px.

        With ``base`` (the width search) it is never processed finer than the base plan, whose
        undistortion table it subsamples (exactly: the coarser grid is every other point).
        """
        cfg = self._config
        roi = cfg.roi_in(intrinsics.width, intrinsics.height)
        if cfg.downsample >= 0:
            levels = cfg.downsample
        else:
            levels = int(np.clip(math.floor(math.log2(max(width / _AUTO_WIDTH_LEVELS, 1.0))), 0,
                                 3))
            # a narrow tape in a big image: each finer level costs 4x and the grey evidence is
            # taken at full resolution anyway, so coarser while the image keeps
            # _MIN_PROCESSING_SIDE px on its shorter side and the tape 2 px
            side = min(roi[2] - roi[0], roi[3] - roi[1])
            while (levels < 3 and side >> (levels + 1) >= _MIN_PROCESSING_SIDE
                   and width / 2 ** (levels + 1) >= 2.0):
                levels += 1
            if base is not None:
                levels = max(levels, base.levels)
        scale = 2 ** levels
        k = int(round(cfg.background_kernel_factor * width / scale)) | 1
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (max(k, 3), max(k, 3)))
        lut = None
        if base is not None:
            step = scale // base.scale
            # (contiguous: to_undistorted indexes it flat)
            lut = None if base.lut is None else np.ascontiguousarray(base.lut[::step, ::step])
        elif intrinsics.has_distortion:
            lut_key = key + (roi, scale)
            if lut_key not in self._luts:
                x0, y0, x1, y1 = roi
                us = np.arange(x0, max(x1, x0 + 1), scale, dtype=np.float64)
                vs = np.arange(y0, max(y1, y0 + 1), scale, dtype=np.float64)
                self._luts = {lut_key: undistortion_table(intrinsics, us, vs)}
            lut = self._luts[lut_key]
        ideal = CameraIntrinsics(intrinsics.width, intrinsics.height, intrinsics.fx, intrinsics.fy,
                                 intrinsics.cx, intrinsics.cy)
        # auto: 5 tape widths, but down to 2.5 when a quarter of the image is shorter than that
        short_side = 0.25 * min(roi[2] - roi[0], roi[3] - roi[1])
        min_length = (cfg.min_length_px if cfg.min_length_px > 0
                      else max(2.5 * width, min(5.0 * width, short_side)))
        if base is not None:
            corners = base.roi_corners
        else:
            x0, y0, x1, y1 = roi
            corners = undistorted_pixels(intrinsics, np.array(
                [[x0, y0], [x1 - 1, y0], [x0, y1 - 1], [x1 - 1, y1 - 1]], float))
        return CameraPlan(key, width, scale, levels, kernel, min_length, roi, lut, ideal, corners)

    def _width_plan(self, width: float) -> CameraPlan:
        """Plan of the current camera for another tape width, cached per width bucket."""
        base = self._plan
        bucket = int(round(_WIDTH_BUCKETS * math.log2(width)))
        if bucket == int(round(_WIDTH_BUCKETS * math.log2(base.width_px))):
            return base
        if bucket not in self._width_plans:
            self._width_plans[bucket] = self._make_plan(
                self._intrinsics, base.key, 2.0 ** (bucket / _WIDTH_BUCKETS), base)
        return self._width_plans[bucket]

    # ------------------------------------------------------------------ public
    def process(self, image: np.ndarray, intrinsics: CameraIntrinsics, stamp: float | None = None,
                channel_order: str = "rgb") -> LineMeasurement:
        """
        Detect the line in an image of the camera described by ``intrinsics``.

        The image is 8-bit grey (H x W) or colour (H x W x 3, ``channel_order`` "rgb" or "bgr").

        ``stamp`` [s] (the image time) drives the continuity timeout; a stamp earlier than the
        previous one (bag loop, simulator reset) resets the tracking.
        """
        if image.dtype != np.uint8 or not (image.ndim == 2
                                           or (image.ndim == 3 and image.shape[2] == 3)):
            raise ValueError("expected an 8-bit single-channel or 3-channel image, "
                             f"got {image.dtype} {image.shape}")
        if image.shape[:2] != (intrinsics.height, intrinsics.width):
            raise ValueError(f"image {image.shape[1]}x{image.shape[0]} does not match the camera "
                             f"{intrinsics.width}x{intrinsics.height}")
        if channel_order not in ("rgb", "bgr"):
            raise ValueError(f"channel_order must be 'rgb' or 'bgr', got {channel_order!r}")
        self._update_continuity(stamp)
        self.prepare(intrinsics)
        result = self._detect_with_width_search(image, channel_order, intrinsics)
        if result.found and stamp is not None:
            self._prev_stamp = stamp
        return result

    def process_image(self, data, width: int, height: int, step: int, encoding: str,
                      intrinsics: CameraIntrinsics, stamp: float | None = None,
                      is_bigendian: bool = False) -> LineMeasurement:
        """
        Decode a sensor_msgs/Image-like buffer and :meth:`process` it.

        ``color_channel`` auto keeps the colours. Raises ImageFormatError for a buffer that is
        no image.
        """
        image, order = decode_frame(data, width, height, step, encoding, is_bigendian,
                                    self._config.color_channel)
        return self.process(image, intrinsics, stamp, order or "rgb")

    # ------------------------------------------------------------------ stages
    def _update_continuity(self, stamp: float | None) -> None:
        if stamp is None:
            return
        if self._last_stamp is not None and stamp < self._last_stamp:
            self.reset()
        elif (self._prev_stamp is not None
              and stamp - self._prev_stamp > self._config.continuity_timeout):
            self._prev_theta = self._prev_rho = None
            self._hyp = None
            self._learned_width = None
        self._last_stamp = stamp

    def _hypotheses(self, frame: FrameImages) -> list[Hypothesis]:
        """(channel, polarity) pairs in the order they are tried; the tracked one first."""
        cfg = self._config
        polarities = ("dark", "light") if cfg.polarity == "auto" else (cfg.polarity,)
        if not frame.colour:
            channels: tuple[str, ...] = ("gray",)
        elif cfg.color_channel == "auto":
            channels = ("gray", "chroma1", "chroma2")
        else:
            channels = (cfg.color_channel,)
        hyps = [Hypothesis(c, p) for c in channels for p in polarities]
        tracked = self._hyp
        if tracked is not None and (tracked in hyps
                                    or (tracked.channel == "colour" and frame.colour
                                        and cfg.color_channel == "auto"
                                        and tracked.polarity in polarities)):
            hyps = [tracked] + [h for h in hyps if h != tracked]
        return hyps

    def _detect_with_width_search(self, image: np.ndarray, order: str,
                                  intr: CameraIntrinsics) -> LineMeasurement:
        """
        Detect at the expected (or the tracked tape's learned) width, else at other widths.

        No line there: once more at the width the best candidate measured (:meth:`_look`);
        still none, and no learned width, the same again from _WIDE_RUNG x the expected width (a
        camera far lower than camera_height, whose tape the first flattening square keeps). A
        line of a second look needs _WIDTH_MIN_CONFIDENCE; a rejected one leaves no tracking state.
        """
        base = self._plan
        primary = base if self._learned_width is None else self._width_plan(self._learned_width)
        pyramid: dict = {}  # the frame's reduced images, shared by all passes
        before = self._tracking_state()
        new_line = self._prev_theta is None
        found, first = self._look(primary, base, image, order, intr, pyramid, 0.0)
        if (found is not None and new_line and primary is base and _WIDE_RUNG > 1.0
                and self._config.tape_width_search
                and found.width_px < _WIDER_TRIGGER * base.width_px):
            return self._wider_tape(found, before, image, order, intr, pyramid)
        if found is not None or not self._config.tape_width_search:
            return first if found is None else found
        hypotheses = first.hypotheses
        if primary is base and _WIDE_RUNG > 1.0:
            wide = self._width_plan(_WIDE_RUNG * base.width_px)
            if wide is not base:
                found, rung = self._look(wide, wide, image, order, intr, pyramid,
                                         _WIDTH_MIN_CONFIDENCE)
                hypotheses += rung.hypotheses
                if found is not None:
                    return replace(found, hypotheses=hypotheses)
        return replace(first, hypotheses=hypotheses)

    def _tracking_state(self) -> tuple:
        """Return what a look leaves for the next frame: the tracked line, hypothesis, width."""
        return self._prev_rho, self._prev_theta, self._hyp, self._learned_width

    def _wider_tape(self, found: LineMeasurement, before: tuple, image: np.ndarray, order: str,
                    intr: CameraIntrinsics, pyramid: dict) -> LineMeasurement:
        """
        Return ``found`` (a new line narrower than expected), or a wider tape the rung finds.

        At the expected width the flattening square (background_kernel_factor widths) removes a
        tape more than that many times wider: a camera far lower than camera_height sees its
        tape that wide, and a grout line or a plank's seam beside it as a line. The rung's look
        (its grey hypotheses, and its chroma ones if ``found`` is below _WIDER_CHROMA_BELOW: a
        coloured tape with no line in the grey image; not ``found``'s own candidates; its second
        looks only at _WIDER x ``found``'s width or more) wins if its line is that much wider,
        stands out more from its floor (contrast-to-noise) and is as confident, or GOOD_ENOUGH.
        It searches from the tracking state ``before`` the frame; ``found``'s is restored if the
        rung's line does not win.
        """
        narrow = self._tracking_state()
        self._prev_rho, self._prev_theta, self._hyp, self._learned_width = before
        wide = self._width_plan(_WIDE_RUNG * self._plan.width_px)
        min_width = _WIDER * max(found.width_px, 1.0)
        ends = undistorted_pixels(intr, np.array(found.endpoints_px, float))
        along = ends[1] - ends[0]
        beside = BesideLine(min_width, 0.5 * (ends[0] + ends[1]),
                            along / max(float(np.hypot(*along)), 1e-9),
                            found.confidence < _WIDER_CHROMA_BELOW)
        wider, rung = self._look(wide, wide, image, order, intr, pyramid, _WIDTH_MIN_CONFIDENCE,
                                 beside)
        hypotheses = found.hypotheses + (rung if wider is None else wider).hypotheses
        if (wider is not None and wider.width_px > min_width
                and wider.features[_LOG_CNR] > found.features[_LOG_CNR]
                and wider.confidence >= min(found.confidence, GOOD_ENOUGH)):
            return replace(wider, hypotheses=hypotheses)
        self._prev_rho, self._prev_theta, self._hyp, self._learned_width = narrow
        return replace(found, hypotheses=hypotheses)

    def _look(self, primary: CameraPlan, anchor: CameraPlan, image: np.ndarray, order: str,
              intr: CameraIntrinsics, pyramid: dict,
              min_confidence: float, beside: BesideLine | None = None
              ) -> tuple[LineMeasurement | None, LineMeasurement]:
        """
        One pass at ``primary``'s width, and one more at the width its best candidate measured.

        Returns (the reported line or None, the measurement to report when there is none). The
        second pass runs only when the first accepted no line and the best candidate measured a
        width at least _WIDTH_OFF away from the pass's and within _WIDTH_RANGE of ``anchor``'s;
        its line must pass on its own evidence at that width, with at least
        _WIDTH_MIN_CONFIDENCE, and confirm the width (:meth:`_width_confirmed`). A line of the
        first pass needs ``min_confidence`` besides the configured one. ``beside``: a look for a
        tape at least that wide beside a line found already (:meth:`_detect`), whose second pass
        is at that width or more.

        The second pass is also asked during the first, once its grey (and tracked) hypotheses
        are done, if their best line is off its width: a line it confirms with GOOD_ENOUGH
        (which would have ended a search at its own width) ends the first pass too, so the
        chroma hypotheses, runners-up and colour projection are not searched at a width that is
        not the tape's.
        """
        base = self._plan
        searching = self._config.tape_width_search
        looks: dict = {}    # (plan's width, hypothesis) -> (plan, second pass)

        def second_look(width: float, features: tuple, hyp: Hypothesis | None
                        ) -> tuple[CameraPlan, DetectionPass] | None:
            if not (width > (0.0 if beside is None else beside.width) and features
                    and not 1.0 / _WIDTH_OFF < width / primary.width_px < _WIDTH_OFF
                    and 1.0 / _WIDTH_RANGE <= width / anchor.width_px <= _WIDTH_RANGE):
                return None
            plan = self._width_plan(width)
            if plan is primary:
                return None
            # only the hypothesis whose line measured that width: the tape's own channel and
            # polarity
            if (plan.width_px, hyp) not in looks:
                looks[plan.width_px, hyp] = plan, self._detect_at(plan, image, order, intr,
                                                                  pyramid, hyp)
            return looks[plan.width_px, hyp]

        def accepted(look: tuple[CameraPlan, DetectionPass] | None, need: float) -> bool:
            if look is None:
                return False
            plan, second = look[0], look[1].measurement
            return (second.found and second.confidence >= max(self._config.min_confidence, need)
                    and self._width_confirmed(second.width_px, plan.width_px,
                                              plan.width_px < primary.width_px))

        taken: list = []

        def early(found: FoundLine) -> DetectionPass | None:
            if found.diag["features"][_LOG_CNR] < _EARLY_LOG_CNR:
                return None
            look = second_look(found.diag["width_px"], found.diag["features"], found.hyp)
            if not accepted(look, max(GOOD_ENOUGH, min_confidence)):
                return None
            taken.append(look)
            return look[1]

        first_pass = self._detect_at(primary, image, order, intr, pyramid,
                                     second_look=early if searching else None, beside=beside)
        first = first_pass.measurement
        if taken:   # first_pass is the second pass, with both passes' hypothesis count
            plan = taken[0][0]
            self._learned_width = None if plan is base else plan.width_px
            return self._report(first_pass), first
        if first.found and first.confidence >= min_confidence:
            self._learned_width = None if primary is base else primary.width_px
            return self._report(first_pass), first
        if first.found:
            first = replace(first, found=False, rho=math.nan, theta=math.nan, confidence=0.0,
                            reason=f"confidence {first.confidence:.2f} < {min_confidence} "
                                   f"(a second look, at {primary.width_px:.1f} px)")
        if not searching:
            return None, first
        look = second_look(first.width_px, first.features, first_pass.measured_by)
        if look is None:
            return None, first
        plan, second_pass = look
        hypotheses = first.hypotheses + second_pass.measurement.hypotheses
        first = replace(first, hypotheses=hypotheses)
        if not accepted(look, _WIDTH_MIN_CONFIDENCE):
            return None, first   # and no tracking state from it
        self._learned_width = None if plan is base else plan.width_px
        return replace(self._report(second_pass), hypotheses=hypotheses), first

    def _report(self, result: DetectionPass) -> LineMeasurement:
        """Return the pass's measurement; its line, if any, becomes the tracked one."""
        if result.track is not None:
            rho, theta, self._hyp = result.track
            self._commit(rho, theta)
        return result.measurement

    @staticmethod
    def _width_confirmed(measured: float, width: float, narrower: bool) -> bool:
        """
        Whether the second pass's line, measured at ``width``, confirms that width.

        Narrower (the danger: seams and grout lines are narrower than tape): within about one
        cross-section sample (w / 8); a tape's flat core keeps its width, a seam or a joint has
        none and comes out narrower again (or wider, as a blurred double joint). Wider: the
        first pass's sections reach only 2 expected widths out and underestimate a wide tape, so
        it may come out wider, not much narrower.
        """
        if narrower:
            return (1.0 - _WIDTH_STEP) * width <= measured <= (1.0 + 3.0 * _WIDTH_STEP) * width
        return measured >= (1.0 - 3.0 * _WIDTH_STEP) * width

    def _detect_at(self, plan: CameraPlan, image: np.ndarray, order: str, intr: CameraIntrinsics,
                   pyramid: dict, only: Hypothesis | None = None,
                   second_look: Callable[[FoundLine], DetectionPass | None] | None = None,
                   beside: BesideLine | None = None) -> DetectionPass:
        """:meth:`_detect` with another plan."""
        saved = self._plan
        self._plan = plan
        try:
            return self._detect(image, order, intr, pyramid, only, second_look, beside)
        finally:
            self._plan = saved

    def _detect(self, image: np.ndarray, order: str, intr: CameraIntrinsics, pyramid: dict,
                only: Hypothesis | None = None,
                second_look: Callable[[FoundLine], DetectionPass | None] | None = None,
                beside: BesideLine | None = None) -> DetectionPass:
        """
        Find the line of the frame: the hypotheses in turn (or ``only`` that one).

        Returns the measurement, the hypothesis of the most confident line examined (None if
        there was none), whose width the width search may follow, and for a reported line the
        tracking state it leaves: nothing is committed here, since the width search may still
        reject a second pass's line. ``second_look`` (the width search's) is asked with the best
        line of the grey hypotheses; a pass it returns is this pass's result. ``beside`` (a look
        for a tape that wide beside a line found already, not on it) tries the grey (and
        tracked) hypotheses, and the chroma ones with ``beside.colour``, with neither runners-up
        nor colour projection.
        """
        cfg = self._config
        plan = self._plan
        x0, y0, x1, y1 = plan.roi
        if x1 - x0 < 8 or y1 - y0 < 8:
            return DetectionPass(LineMeasurement.none(f"region of interest {cfg.roi} leaves "
                                                      f"{max(x1 - x0, 0)}x{max(y1 - y0, 0)} px"))
        frame = FrameImages(image, order, plan, cfg.smoothing_sigma, pyramid)
        search = PassSearch(new_line=self._prev_theta is None)
        if self._prev_theta is not None:
            # tracking: the line is where the last one was, so the next hypotheses need not be
            # tried once a line there is good enough to report
            search.continues = lambda f: (f.support >= plan.min_length_px
                                          and self._continuity_distance(*self._features(
                                              f.centre, f.direction, plan.ideal)) <= 1.0)
            search.min_confidence = cfg.min_confidence
        # 1. the grey channel's hypotheses (and the tracked one), in turn; the chroma ones wait,
        #    ranked by their cheap stages
        hyps = self._hypotheses(frame) if only is None else [only]
        in_turn = [h for h in hyps if h.channel not in _SCREENED or h == self._hyp]
        screened: list[tuple[float, int, HypothesisFront]] = []
        for hyp in in_turn:
            search.tried += 1
            front = self._front(frame, hyp, intr, beside)
            if isinstance(front, LineMeasurement):
                search.consider(front)
            elif search.consider(front.back(search.runners_up)):
                break
        # the width search: the best line so far, off this pass's width, has a second look at
        # its own width first; a line confirmed there ends this pass
        if second_look is not None and not search.done and search.best is not None:
            second = second_look(search.best)
            if second is not None:
                return second._replace(measurement=replace(
                    second.measurement, hypotheses=search.tried + second.measurement.hypotheses))
        quick = beside is not None    # a look beside a line found: the hypotheses only
        if (not quick or beside.colour) and not search.done:
            for hyp in (h for h in hyps if h not in in_turn):
                search.tried += 1
                front = self._front(frame, hyp, intr, beside)
                if isinstance(front, LineMeasurement):
                    search.consider(front)
                else:
                    screened.append((-front.score, len(screened), front))
        # 2. the best chroma hypotheses; 3. the runners-up of all; 4. the colour of the best line
        ranked = [front for _, _, front in sorted(screened)]
        backed = 0
        if not search.done:
            for front in ranked[:_SCREENED_KEEP]:
                backed += 1
                if search.consider(front.back(search.runners_up)):
                    break
        if not quick and not search.done:
            search.runners_up.sort(key=lambda sr: -sr[0])
            for _, finish in search.runners_up[:_RUNNERS_UP]:
                if search.consider(finish()):
                    break
        if not quick and not search.done and only is None:
            self._project(frame, search, intr)
        longer = None
        if (search.best is not None and search.best.confidence >= cfg.min_confidence
                and self._prev_theta is None and only is None and not quick):
            longer = self._longer_line(search, ranked[backed:],
                                       max(cfg.min_confidence, _WIDTH_MIN_CONFIDENCE))
        best, first_failure, tried = search.best, search.first_failure, search.tried
        twin = None
        if self._prev_theta is None:
            # a new line only (a tracked tape keeps its parallel neighbours: a loop's other
            # side): the most confident acceptable line without a parallel twin
            lines = sorted(search.lines, key=lambda f: -f.confidence)
            for line in ([longer] if longer is not None else []) + lines:
                if line.confidence < cfg.min_confidence:
                    break
                if line.support < plan.min_length_px:
                    continue
                if not line.has_twin():
                    best, twin = line, None
                    break
                twin = twin or line
            if twin is not None:
                return DetectionPass(LineMeasurement.none(
                    "a parallel line of the same width and contrast beside it, or a grid of "
                    "them crossing it: floor structure (grout, seams), not tape",
                    **dict(twin.diag, hypotheses=tried)), twin.hyp)
        if best is None:
            failure = first_failure or LineMeasurement.none("no line")
            return DetectionPass(replace(failure, hypotheses=tried))
        diag = dict(best.diag, hypotheses=tried)
        centre, direction = best.centre, best.direction
        if best.support >= plan.min_length_px and best.confidence >= cfg.min_confidence:
            precise = self._precise_line(frame, best, intr)
            if precise is not None:
                centre, direction = precise
        rho, theta = self._features(centre, direction, plan.ideal)
        rho, theta, sign = self._resolve(rho, theta)
        travel = sign * direction
        along = sign * (best.proj + (best.centre - centre) @ direction)
        p_start, p_end = centre + travel * along.min(), centre + travel * along.max()
        endpoints = to_distorted(np.array([p_start, p_end]), intr)
        diag.update(endpoints_px=(tuple(endpoints[0]), tuple(endpoints[1])))
        if best.support < plan.min_length_px:
            return DetectionPass(LineMeasurement.none(
                f"tape support {best.support:.0f} px < min_length_px", **diag), best.hyp)
        if best.confidence < cfg.min_confidence:
            return DetectionPass(LineMeasurement.none(
                f"confidence {best.confidence:.2f} < min_confidence", **diag), best.hyp)
        out_theta = theta if cfg.unwrap_theta else wrap_angle(theta)
        measurement = LineMeasurement(True, rho, out_theta, best.confidence, **diag)
        return DetectionPass(measurement, best.hyp, (rho, theta, best.hyp))

    def _precise_line(self, frame: FrameImages, line: FoundLine,
                      intr: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray] | None:
        """
        Re-fit an imprecise line through the tape's centres at full resolution, or None.

        Only when the pixel fit leaves the direction uncertain by more than _PRECISE_ABOVE (a
        short segment, or a wide tape processed at a coarse level). Up to _PRECISE_SECTIONS
        cross-sections (+-1.5 widths, w / 16 apart) of the hypothesis's channel at full
        resolution give each edge where the profile crosses half-way between the core and that
        side (interpolated); the centres, fitted robustly, give the line. Kept only with
        _PRECISE_MIN_SECTIONS sections, within a quarter width of the pixel fit and if their
        scatter makes the direction _PRECISE_GAIN x as certain as the pixel fit's.
        """
        plan = self._plan
        d = line.diag
        n, rms = d.get("inliers", 0), d.get("residual_px", 0.0)
        uncertainty = rms * math.sqrt(12.0 / max(n, 1)) / max(line.support, 1.0)   # [rad]
        if n < 3 or uncertainty <= _PRECISE_ABOVE:
            return None
        w = plan.width_px
        lo, hi = float(line.proj.min()), float(line.proj.max())
        k = int(min(max((hi - lo) / (0.5 * w), _PRECISE_MIN_SECTIONS), _PRECISE_SECTIONS))
        pos = lo + (np.arange(k) + 0.5) * ((hi - lo) / k)
        step = w / 16.0
        t = np.arange(-24, 25) * step
        centre, direction = line.centre, line.direction
        px = (centre[0] + pos * direction[0])[:, None] + t * -direction[1]
        py = (centre[1] + pos * direction[1])[:, None] + t * direction[0]
        if intr.has_distortion:
            p = intr.normalized_to_pixels(np.column_stack((((px - intr.cx) / intr.fx).ravel(),
                                                           ((py - intr.cy) / intr.fy).ravel())))
            px, py = p[:, 0].reshape(px.shape), p[:, 1].reshape(py.shape)
        x0, y0, x1, y1 = plan.roi
        outside = (px < x0) | (px > x1 - 1) | (py < y0) | (py > y1 - 1)
        bx0, by0 = max(int(px.min()) - 1, x0), max(int(py.min()) - 1, y0)
        bx1, by1 = min(int(px.max()) + 3, x1), min(int(py.max()) + 3, y1)
        if bx1 - bx0 < 2 or by1 - by0 < 2:
            return None
        prof = cv2.remap(frame.full_channel(line.hyp, (bx0, by0, bx1, by1)),
                         (px - bx0).astype(np.float32), (py - by0).astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
        sign = 1.0 if line.hyp.polarity == "dark" else -1.0
        prof = sign * prof          # the tape low
        # medians of odd counts: the middle of a partition
        core = np.partition(prof[:, 20:29], 4, axis=1)[:, 4]     # +-0.25 w
        left = np.partition(prof[:, :7], 3, axis=1)[:, 3]        # 1.1-1.5 w out
        right = np.partition(prof[:, 42:], 3, axis=1)[:, 3]
        noise = 1.4826 * median_1d(np.abs(np.concatenate((prof[:, :7] - left[:, None],
                                                          prof[:, 42:] - right[:, None]))
                                          .ravel()))
        ok = ~outside.any(axis=1) & (np.minimum(left, right) - core > 3.0 * max(noise, 1.0))
        edges = []
        for half, side in ((0.5 * (core + right), prof[:, 24:]), (0.5 * (core + left),
                                                                  prof[:, 24::-1])):
            inside = side < half[:, None]
            run = np.logical_and.accumulate(inside, axis=1).sum(axis=1)
            ok &= (run >= 1) & (run < side.shape[1])
            rows = np.arange(k)
            p_in = side[rows, np.clip(run - 1, 0, side.shape[1] - 1)]
            p_out = side[rows, np.clip(run, 0, side.shape[1] - 1)]
            with np.errstate(invalid="ignore", divide="ignore"):
                frac = np.clip((half - p_in) / (p_out - p_in), 0.0, 1.0)
            edges.append((run - 1 + frac) * step)
        width = edges[0] + edges[1]
        ok &= (width >= 0.6 * w) & (width <= 1.4 * w)
        if np.count_nonzero(ok) < _PRECISE_MIN_SECTIONS:
            return None
        x, off = pos[ok], 0.5 * (edges[0] - edges[1])[ok]
        a, b, resid = straight_fit(x, off)
        keep = np.abs(resid) <= 3.0 * 1.4826 * median_1d(np.abs(resid)) + 1e-9
        if not keep.all() and np.count_nonzero(keep) >= _PRECISE_MIN_SECTIONS:
            x, off = x[keep], off[keep]     # without the sections 3 MADs off
            a, b, resid = straight_fit(x, off)
        # the centres' own scatter must make the direction at least twice as certain (a worn
        # edge or a noisy channel moves them)
        scatter = 1.4826 * median_1d(np.abs(resid))
        span = float(x.max() - x.min())
        if (span <= 0.0 or _PRECISE_GAIN * scatter * math.sqrt(12.0 / len(x)) / span > uncertainty
                or max(abs(a + b * lo), abs(a + b * hi)) > 0.25 * w):
            return None
        normal = np.array([-direction[1], direction[0]])
        new_dir = direction + b * normal
        return centre + a * normal, new_dir / np.linalg.norm(new_dir)

    @staticmethod
    def _longer_line(search: PassSearch, unbacked: list[HypothesisFront],
                     min_confidence: float) -> FoundLine | None:
        """
        Find a clearly longer convincing line than the search's (None: there is none).

        Only when the search's line ends inside the image: a branch or a crossing tape is
        shorter than the tape it leaves. The lines examined, the other candidates of the line's
        hypothesis and the screened hypotheses not finished whose components could be _LONGER x
        as long: a line that long, without a twin and with ``min_confidence`` (that of a second
        look at the frame), is preferred. (The hypotheses not tried at all are left: their cheap
        stages cost 10 % more CPU on all frames, for 1 frame in 1,350.)
        """
        best = search.best
        if best is None or best.diag.get("coverage", 1.0) >= _PARTIAL_COVERAGE:
            return None
        longer = None

        def prefer(found: FoundLine | LineMeasurement, examined: bool = False) -> None:
            nonlocal longer
            need = _LONGER * (best if longer is None else longer).support
            if (isinstance(found, FoundLine) and found.confidence >= min_confidence
                    and found.support >= need and not found.has_twin()):
                longer = found
                if not examined:
                    search.lines.append(found)

        for line in sorted(search.lines, key=lambda f: -f.support):
            if line is not best:
                prefer(line, examined=True)
        for _, finish in best.alternatives:
            prefer(finish())
        for front in unbacked:   # longest first
            if front.score < _LONGER * (best if longer is None else longer).support:
                break
            prefer(front.back([]))
        return longer

    def _flatten(self, img: np.ndarray, polarity: str) -> np.ndarray:
        """Flattened contrast image (uint8, tape bright) of a processing-resolution channel."""
        kernel = self._plan.kernel
        if polarity == "dark":
            floor = cv2.morphologyEx(img, cv2.MORPH_CLOSE, kernel)
            resp = cv2.subtract(floor, img)
        else:
            floor = cv2.morphologyEx(img, cv2.MORPH_OPEN, kernel)
            resp = cv2.subtract(img, floor)
        if self._config.normalize_illumination:
            # contrast relative to the local level, rescaled so a mid-grey floor keeps its levels
            resp = cv2.divide(resp, cv2.max(floor, 16), scale=128.0)
        return resp

    def _line_filtered(self, resp: np.ndarray) -> np.ndarray:
        """
        Max over 8 orientations of a 9 px line average.

        The tape (long) keeps its contrast, floor texture blotches (short) are averaged down.
        """
        if self._line_kernels is None:
            kernels = []
            for i in range(8):
                k = np.zeros((9, 9), np.float32)
                a = math.pi * i / 8
                for t in np.linspace(-4.0, 4.0, 36):
                    k[int(round(4 + t * math.sin(a))), int(round(4 + t * math.cos(a)))] = 1.0
                kernels.append(k / k.sum())
            self._line_kernels = kernels
        out = cv2.filter2D(resp, -1, self._line_kernels[0])
        for k in self._line_kernels[1:]:
            out = cv2.max(out, cv2.filter2D(resp, -1, k))
        return out

    @staticmethod
    def _auto_threshold(hist: np.ndarray) -> tuple[float, float, float]:
        """(Otsu threshold, background median, noise sigma from the MAD) of a 256-bin histogram."""
        cdf = np.cumsum(hist)
        total = cdf[-1]
        lo, median, hi = np.searchsorted(cdf, total * _QUARTILES)
        sigma = max(float(hi - lo) / 1.349, 0.5)    # IQR of a normal distribution
        w0 = cdf
        m0 = np.cumsum(hist * _LEVELS)
        w1 = total - w0
        # between-class variance; 0 where a class is empty (the division is skipped there)
        den = w0 * w1
        between = np.divide((m0[-1] * w0 - m0 * total) ** 2, den, out=np.zeros(256),
                            where=den != 0.0)
        otsu = float(np.argmax(between))
        return otsu, float(median), sigma

    def _project(self, frame: FrameImages, search: PassSearch,
                 intr: CameraIntrinsics) -> None:
        """
        Try the colour direction of the largest tape/floor separation of the best line so far.

        Colour frames with color_channel auto only.
        """
        best = search.best
        if not (frame.colour and self._config.color_channel == "auto" and best is not None
                and best.profile_colours is not None):
            return
        tape, floor = best.profile_colours
        u = floor - tape
        norm = float(np.linalg.norm(u))
        if norm < 4.0:
            return
        u = u / norm
        hyp = Hypothesis("colour", "dark",
                         tuple(float(v) for v in u) + (float(192.0 - u @ floor),))
        search.tried += 1
        found = self._detect_in(frame, hyp, intr, [])
        # fitted to the best line's own colours, the projection must show a tape's width: not
        # the narrowest the sections measure (their core), which is a grout line or a seam
        if (not isinstance(found, LineMeasurement)
                and found.diag["width_px"] >= _PROJECTION_MIN_WIDTH * self._plan.width_px):
            search.consider(found)

    def _detect_in(self, frame: FrameImages, hyp: Hypothesis, intr: CameraIntrinsics,
                   runners_up: list) -> FoundLine | LineMeasurement:
        """
        Find the line of one hypothesis (or why there is none), with a calibrated confidence.

        Its next longest candidates are appended to ``runners_up`` as (support, finish): the
        caller finishes the longest of them when no hypothesis gave a convincing line.
        """
        front = self._front(frame, hyp, intr)
        return front if isinstance(front, LineMeasurement) else front.back(runners_up)

    def _front(self, frame: FrameImages, hyp: Hypothesis, intr: CameraIntrinsics,
               beside: BesideLine | None = None) -> HypothesisFront | LineMeasurement:
        """One hypothesis's cheap stages (contrast image, threshold, components), or why none."""
        cfg = self._config
        plan = self._plan
        scale = plan.scale
        img = frame.get(hyp)
        resp = self._flatten(img, hyp.polarity)
        # The mask may come from a line-filtered copy; the fit's weights always come from `resp`.
        detect = self._line_filtered(resp) if cfg.line_filter else resp
        hist = cv2.calcHist([detect], [0], None, [256], [0, 256]).ravel()
        otsu, median, noise = self._auto_threshold(hist)
        if cfg.threshold > 0:
            thr = cfg.threshold
        else:
            thr = max(otsu, median + cfg.noise_factor * noise, cfg.min_contrast)
        mask = cv2.threshold(detect, thr, 1, cv2.THRESH_BINARY)[1]
        nz = cv2.findNonZero(mask)
        diag = dict(threshold=thr, polarity=hyp.polarity, channel=hyp.channel)
        if nz is None:
            return LineMeasurement.none("no pixel above the threshold", **diag)
        nz = nz.reshape(-1, 2)
        # flat pixel indices: take() with them is 2-10x faster than indexing with (ys, xs)
        flat = nz[:, 1] * mask.shape[1] + nz[:, 0]
        # Labels only (the stats variant costs 4x more); areas come from the mask pixels.
        _, labels = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
        point_labels = labels.ravel().take(flat)
        resp_values = resp.ravel().take(flat)
        values = resp_values if detect is resp else detect.ravel().take(flat)
        # > 0 on the mask (without the line filter); the floor keeps line-filtered pixels in
        weights = np.maximum(resp_values.astype(np.float64) - 0.5 * thr, 1.0)
        pts = to_undistorted(nz, flat, plan)

        sizes = np.bincount(point_labels)
        min_area = plan.min_length_px / scale  # a 1 px wide strip of the minimum length
        big = np.flatnonzero(sizes >= min_area)
        big = big[big > 0]  # label 0 is the background
        order = big[np.argsort(-sizes[big], kind="stable")][:cfg.max_candidates]
        comps = []
        for lab in order:
            comp = pts.compress(point_labels == lab, axis=0)
            # a candidate's support is at most the component's extent plus one bin, and at most
            # one bin per point
            cx, cy = comp[:, 0], comp[:, 1]
            bound = min(math.hypot(cx.max() - cx.min(), cy.max() - cy.min()) + scale,
                        len(comp) * scale)
            if bound >= plan.min_length_px:
                comps.append((comp, bound))
        return HypothesisFront(
            max((b for _, b in comps), default=0.0),
            lambda runners_up: self._back(frame, hyp, intr, runners_up, comps, pts, weights,
                                          detect, img, values, median, noise, min_area, diag,
                                          beside))

    def _back(self, frame: FrameImages, hyp: Hypothesis, intr: CameraIntrinsics,
              runners_up: list, comps: list, pts: np.ndarray, weights: np.ndarray,
              detect: np.ndarray, img: np.ndarray, values: np.ndarray, median: float,
              noise: float, min_area: float, diag: dict,
              beside: BesideLine | None = None) -> FoundLine | LineMeasurement:
        """
        One hypothesis's expensive stages: candidate lines, the choice refined and judged.

        ``beside``: candidates on that line (within half its own width and a processing pixel,
        and _ON_LINE) are dropped.
        """
        plan = self._plan
        scale = plan.scale
        half_band = 0.5 * plan.width_px + 1.0 * scale
        candidates = []
        # Without a tracked line only the 3 longest candidates are used (the choice and the
        # runners-up), so a component that cannot beat the third longest needs no fit.
        untracked = self._prev_theta is None
        longest = [plan.min_length_px] * 3   # the 3 longest supports so far, ascending
        for comp, bound in comps:
            if untracked and bound < longest[0]:
                continue
            for cand in fit_candidates(comp, half_band, scale, int(min_area)):
                if beside is not None and on_line(cand, beside, 0.25 * beside.width + scale):
                    continue
                if cand.support >= plan.min_length_px:
                    candidates.append(cand)
                    if cand.support > longest[0]:
                        longest = sorted(longest[1:] + [cand.support])
        diag = dict(diag, candidates=len(candidates))
        if not candidates:
            return LineMeasurement.none("no elongated component", **diag)
        chosen = self._choose(candidates)

        def finish(cand: Candidate) -> FoundLine | LineMeasurement:
            return self._refine(cand, pts, weights, half_band, detect, values, median, noise,
                                frame, hyp, img, intr, dict(diag))

        found = finish(chosen)
        others = sorted((c for c in candidates if c is not chosen),
                        key=lambda c: -c.support)[:_RUNNERS_UP]
        if isinstance(found, LineMeasurement) or found.confidence < GOOD_ENOUGH:
            runners_up.extend((c.support, lambda c=c: finish(c)) for c in others)
        elif found.diag["coverage"] < _PARTIAL_COVERAGE:
            found.alternatives = [(c.support, lambda c=c: finish(c)) for c in others]
        return found

    def _refine(self, chosen: Candidate, pts: np.ndarray, weights: np.ndarray, half_band: float,
                detect: np.ndarray, values: np.ndarray, median: float, noise: float,
                frame: FrameImages, hyp: Hypothesis, img: np.ndarray, intr: CameraIntrinsics,
                diag: dict) -> FoundLine | LineMeasurement:
        """Sub-pixel fit on all mask pixels near a candidate (collinear pieces included)."""
        plan = self._plan
        x0, y0, x1, y1 = plan.roi
        centre, direction = chosen.centre, chosen.direction
        band = 1.5 * half_band
        sel = None
        for _ in range(3):
            normal = np.array([-direction[1], direction[0]])
            dist = minus_point(pts, centre) @ normal
            new_sel = np.abs(dist) <= band
            if sel is not None and np.array_equal(new_sel, sel):
                break   # the same points give the same line: a fixed point
            sel = new_sel
            inl = pts.compress(sel, axis=0)
            if len(inl) < 3:
                return LineMeasurement.none("refinement lost the line", **diag)
            new_centre, new_dir, rms, rel = weighted_axis(inl, weights.compress(sel))
            if new_dir @ direction < 0:
                new_dir = -new_dir
            centre, direction = new_centre, new_dir
        proj = rel @ direction   # rel = inl - centre
        keep = same_tape(inl, rel, proj, direction, (chosen.centre - centre) @ direction,
                         plan.width_px)
        if keep is not None:
            inl = inl.compress(keep, axis=0)
            centre, direction, rms, rel = weighted_axis(inl, weights.compress(sel).compress(keep))
            if direction @ chosen.direction < 0:
                direction = -direction
            proj = rel @ direction
        support, lo, hi = support_and_extent(proj, bin_px=float(plan.scale))
        box = (x0 - 0.5, y0 - 0.5, x1 - 0.5, y1 - 0.5)
        chord = max(chord_length(centre, direction, box), support)
        coverage = min(1.0, support / max(chord, 1e-9))
        contrast = median_1d(values.compress(sel)) - median  # values: detect at the points
        cnr = contrast / noise
        evidence, colours = measure_evidence(plan, frame, hyp, img, centre, direction, proj, lo,
                                             hi, intr)
        features = dict(evidence, log_length=math.log(max(support, 1.0) / plan.width_px),
                        coverage=coverage)
        z = CALIBRATION[0] + sum(wt * features[name] for wt,
                                 name in zip(CALIBRATION[1:], CALIBRATION_FEATURES))
        confidence = float(1.0 / (1.0 + math.exp(-min(max(z, -50.0), 50.0))))
        diag.update(support_px=support, coverage=coverage, contrast_to_noise=cnr, residual_px=rms,
                    inliers=len(inl), edge_pairs=evidence["edge_pairs"],
                    width_px=evidence["width"],
                    features=tuple(features[name] for name in CALIBRATION_FEATURES))
        if self.evidence_hook is not None:
            self.evidence_hook(centre, direction, diag["features"])
        return FoundLine(hyp, centre, direction, proj, support, confidence, diag, colours,
                         lambda: has_parallel_twin(plan, detect, centre, direction, lo, hi,
                                                   intr))

    @staticmethod
    def _features(centre: np.ndarray, direction: np.ndarray,
                  ideal: CameraIntrinsics) -> tuple[float, float]:
        p = ideal.pixels_to_image_plane(np.array([centre, centre + 100.0 * direction]))
        return features_from_points(p[0], p[1])

    def _continuity_distance(self, rho: float, theta: float) -> float:
        """Normalised distance of a candidate (either direction) to the previous line."""
        best = math.inf
        for r, t in ((rho, theta), (-rho, theta + math.pi)):
            dt = abs(wrap_angle(t - self._prev_theta)) / self._config.max_jump_theta
            dr = abs(r - self._prev_rho) / self._config.max_jump_rho
            best = min(best, max(dt, dr))
        return best

    def _choose(self, candidates: Sequence[Candidate]) -> Candidate:
        dominant = max(candidates, key=lambda c: c.support)
        if self._prev_theta is None:
            return dominant
        ideal = self._plan.ideal
        dists = [self._continuity_distance(*self._features(c.centre, c.direction, ideal))
                 for c in candidates]
        k = int(np.argmin(dists))
        return candidates[k] if dists[k] <= 1.0 else dominant

    def _resolve(self, rho: float, theta: float) -> tuple[float, float, int]:
        """
        Pick the direction of travel.

        (rho, theta [unwrapped], +1 if the fitted direction was kept).
        """
        if self._prev_theta is None:
            ref = self._config.forward_direction
            keep = math.cos(theta - ref) >= 0.0
            rho_c, theta_c = (rho, theta) if keep else (-rho, theta + math.pi)
            return rho_c, ref + wrap_angle(theta_c - ref), 1 if keep else -1
        d_keep = abs(wrap_angle(theta - self._prev_theta))
        keep = d_keep <= math.pi / 2
        rho_c, theta_c = (rho, theta) if keep else (-rho, theta + math.pi)
        return rho_c, self._prev_theta + wrap_angle(theta_c - self._prev_theta), 1 if keep else -1

    def _commit(self, rho: float, theta_unwrapped: float) -> None:
        self._prev_rho, self._prev_theta = rho, theta_unwrapped
