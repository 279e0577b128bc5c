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
Line (tape) detection in a downward camera image -> image-plane features (rho, theta).

Pipeline (docs/line_detector.md explains the choices):

1. grey image, region of interest, ``downsample`` pyramid levels (cv2.pyrDown, which also
   low-pass filters) and a Gaussian of ``smoothing_sigma`` against sensor noise;
2. background flattening: morphological black-hat (dark tape) or top-hat (light tape) with a
   square a few tape widths wide, so that floor shading and illumination gradients vanish and
   only thin structures of the tape's polarity remain (optionally divided by the local floor
   level to make the contrast independent of the illumination);
3. threshold: fixed, or automatic = max(Otsu, background median + k * noise sigma (MAD),
   min_contrast); connected components of the mask are the line candidates;
4. each candidate gets a robust line (PCA, or RANSAC when it is not a clean strip, e.g. two
   crossing tapes); the dominant one (longest support) is chosen, or, while tracking, the one
   continuous with the previous frame;
5. refinement: every mask pixel within a band around that line (all collinear pieces, so a
   partly occluded tape counts whole), weighted by its flattened contrast, in undistorted pixel
   coordinates; weighted total least squares (principal axis) with band re-selection.
   Sub-pixel: the symmetric cross-section profile makes the weighted centre unbiased;
6. (rho, theta) from two points of the fitted line through CameraIntrinsics and
   ``features_from_points``; the (rho, theta) ~ (-rho, theta + pi) ambiguity is resolved with
   the direction of travel: closest to the previous theta, or on the first frame within
   +-90 deg of ``forward_direction``;
7. confidence in [0, 1] = coverage of the visible chord by tape pixels x contrast-to-noise term;
   below ``min_confidence`` (or support shorter than ``min_length``) -> no line.

No rclpy here: the node converts messages and calls :class:`LineDetector`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, NamedTuple, Sequence

import cv2
import numpy as np

from .camera import CameraIntrinsics, features_from_points, wrap_angle

POLARITIES = ("auto", "dark", "light")

# ROS sensor_msgs/image_encodings -> (bytes per pixel, channels)
_ENCODINGS = {
    "mono8": (1, 1), "8UC1": (1, 1),
    "bgr8": (3, 3), "rgb8": (3, 3), "8UC3": (3, 3),
    "bgra8": (4, 4), "rgba8": (4, 4),
    "mono16": (2, 1), "16UC1": (2, 1),
    "bayer_rggb8": (1, 1), "bayer_bggr8": (1, 1), "bayer_gbrg8": (1, 1), "bayer_grbg8": (1, 1),
}
# ROS Bayer names -> OpenCV codes (OpenCV names the pattern by the second row; cv_bridge's mapping)
_BAYER_TO_GRAY = {
    "bayer_rggb8": cv2.COLOR_BayerBG2GRAY, "bayer_bggr8": cv2.COLOR_BayerRG2GRAY,
    "bayer_gbrg8": cv2.COLOR_BayerGR2GRAY, "bayer_grbg8": cv2.COLOR_BayerGB2GRAY,
}
SUPPORTED_ENCODINGS = tuple(_ENCODINGS)
CHANNELS = ("auto", "gray", "red", "green", "blue")
# Logistic calibration of the confidence (bench/bench_detector_floors.py --fit on the dev seed):
# intercept, then the weights of _evidence's features in _FEATURES order.
_FEATURES = ("edge_pairs", "log_cnr", "width_dev", "wander", "log_length", "coverage")
_CALIBRATION = (-4.693, 3.705, 0.113, -10.194, -33.725, 1.419, 2.349)
_LEVELS = np.arange(256, dtype=np.float64)   # grey levels of a histogram's bins
_QUARTILES = np.array([0.25, 0.5, 0.75])
_GOOD_ENOUGH = 0.9       # a hypothesis this confident ends the search (auto polarity / channel)
# RANSAC: points sampled from a large component, pairs of sample points drawn (fractions of the
# count; drawn once, so that every frame is detected the same way whatever came before it)
_RANSAC_SAMPLE = np.sort(np.random.default_rng(0).random(400))
_RANSAC_PAIRS = np.random.default_rng(1).random((2, 128))
_RANSAC_BLOCK = 200      # sample points scored at once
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
_LOG_CNR = _FEATURES.index("log_cnr")
# colour projection: a line narrower than this x the width is no tape (the sections' core, 5
# samples of w / 8, is the narrowest they measure)
_PROJECTION_MIN_WIDTH = 0.66
# parallel twins (floor structure): positions along the line, the gap [tape widths], the
# twin's contrast relative to the line's, its width within this factor of the line's
_TWIN_POSITIONS = 16
_TWIN_GAP = 2.0
_TWIN_CONTRAST = 0.7
_TWIN_WIDTH = 1.5
# a grid (floor structure too): this many lines of the line's width and contrast cross it, each
# seen on the rails this many widths out on both sides, at most _GRID_SHIFT widths apart along
# the line (a crossing at 30 deg or more to the line)
_GRID_CROSSINGS = 2
_GRID_RAIL = 2.0
_GRID_SHIFT = 7.0
# a new line narrower than this x the expected width may be floor structure beside a wider tape
# that the flattening square hid: the rung is searched too, for a tape _WIDER x as wide
_WIDER_TRIGGER = 0.9
_WIDER = 2.0
_WIDER_CHROMA_BELOW = _GOOD_ENOUGH   # ... with the chroma hypotheses after a line less sure
_ON_LINE = math.radians(3.0)
_WIDE_RUNG = 3.0         # no line within _WIDTH_RANGE: the search again from this x the width
# a piece of the fit's band beyond a gap of this many widths must be a stretch of the same tape
# (beyond an occluder) to stay in the fit: this long, this parallel, this close to its centre
_PIECE_GAP = 2.0
_PIECE_MIN_LENGTH = 2.0
_PIECE_MAX_ANGLE = math.radians(5.0)
_PIECE_MAX_OFFSET = 0.25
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


class ImageFormatError(ValueError):
    """
    The image buffer cannot be interpreted.

    ``kind`` names the problem (size, encoding, step, length).
    """

    def __init__(self, message: str, kind: str) -> None:
        super().__init__(message)
        self.kind = kind


def image_to_gray(data, width: int, height: int, step: int, encoding: str,
                  is_bigendian: bool = False, channel: str = "gray") -> np.ndarray:
    """
    8-bit grey H x W view/copy of a sensor_msgs/Image-like buffer, honouring ``step``.

    ``channel`` (colour encodings only): "gray" (or "auto") = luma, or one of "red", "green",
    "blue" (a coloured tape whose luma is close to the floor's stands out in one channel).
    Raises ImageFormatError with the reason when the buffer does not describe an image.
    """
    if channel not in CHANNELS:
        raise ValueError(f"channel must be one of {CHANNELS}, got {channel!r}")
    if width <= 0 or height <= 0:
        raise ImageFormatError(f"zero-sized image ({width}x{height})", "size")
    if encoding not in _ENCODINGS:
        raise ImageFormatError(f"unsupported encoding '{encoding}' "
                               f"(supported: {', '.join(SUPPORTED_ENCODINGS)})", "encoding")
    bpp, channels = _ENCODINGS[encoding]
    if step < width * bpp:
        raise ImageFormatError(
            f"step {step} < width {width} x {bpp} bytes per pixel for {encoding}", "step")
    buf = np.frombuffer(data, dtype=np.uint8)
    if buf.size != height * step:
        raise ImageFormatError(
            f"data length {buf.size} != height {height} x step {step} = {height * step}", "length")
    if bpp == 2:
        if step % 2:
            raise ImageFormatError(f"odd step {step} for 16-bit encoding {encoding}", "step")
        dtype = ">u2" if is_bigendian else "<u2"
        rows = np.frombuffer(data, dtype=dtype).reshape(height, step // 2)
        img16 = rows[:, :width]
        peak = int(img16.max())
        # Scale by the frame's peak: 10/12-bit sensors in 16-bit words keep their contrast.
        return cv2.convertScaleAbs(img16.astype(np.float32), alpha=255.0 / max(peak, 1))
    rows = buf.reshape(height, step)[:, :width * bpp]
    if channels == 1:
        if encoding in _BAYER_TO_GRAY:
            return cv2.cvtColor(np.ascontiguousarray(rows), _BAYER_TO_GRAY[encoding])
        return rows
    img = rows.reshape(height, width, channels)
    if channel not in ("gray", "auto"):
        order = "rgb" if encoding.startswith("rgb") else "bgr"
        return cv2.extractChannel(img, order.index(channel[0]))
    code = {"bgr8": cv2.COLOR_BGR2GRAY, "8UC3": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY}[encoding]
    return cv2.cvtColor(img, code)


def decode_image(data, width: int, height: int, step: int, encoding: str,
                 is_bigendian: bool = False) -> tuple[np.ndarray, str]:
    """
    (image, channel order) of a sensor_msgs/Image-like buffer.

    Colour encodings give an H x W x 3 view/copy and "rgb" or "bgr" (alpha dropped), every
    other one image_to_gray's H x W grey image and "". Raises ImageFormatError like
    image_to_gray.
    """
    if encoding not in _ENCODINGS or _ENCODINGS[encoding][1] == 1:
        return image_to_gray(data, width, height, step, encoding, is_bigendian), ""
    gray_or_error = None
    if width <= 0 or height <= 0 or step < width * _ENCODINGS[encoding][0] \
            or np.frombuffer(data, dtype=np.uint8).size != height * step:
        gray_or_error = image_to_gray(data, width, height, step, encoding, is_bigendian)  # raises
    del gray_or_error
    bpp, channels = _ENCODINGS[encoding]
    rows = np.frombuffer(data, dtype=np.uint8).reshape(height, step)[:, :width * bpp]
    img = rows.reshape(height, width, channels)
    order = "rgb" if encoding.startswith("rgb") else "bgr"
    if channels == 4:
        img = cv2.cvtColor(img, cv2.COLOR_RGBA2RGB)  # drops alpha; keeps the order
    return img, order


def decode_frame(data, width: int, height: int, step: int, encoding: str, is_bigendian: bool,
                 color_channel: str) -> tuple[np.ndarray, str]:
    """
    Decode an image buffer as the detector reads it: (image, channel order '' | 'rgb' | 'bgr').

    ``color_channel`` auto keeps the colours; otherwise one grey channel (order ''). Raises
    ImageFormatError for a buffer that is no image.
    """
    if color_channel == "auto":
        return decode_image(data, width, height, step, encoding, is_bigendian)
    return image_to_gray(data, width, height, step, encoding, is_bigendian, color_channel), ""


@dataclass(frozen=True)
class DetectorConfig:
    """Detector parameters (pixel sizes refer to the full-resolution image)."""

    # "auto" (per frame), "dark" (tape darker than the floor), "light"
    polarity: str = "auto"
    # colour images: "auto", "gray" (luma), "red", "green", "blue"
    color_channel: str = "auto"
    # [m] tape width, turned into pixels with the focal length and camera_height
    tape_width_m: float = 0.05
    camera_height: float = 1.0         # [m] camera above the floor (a downward camera)
    tape_width_px: float = 0.0         # > 0: expected tape width [px], overrides tape_width_m
    # no line at the expected width: one more pass at the width the best candidate measured
    # (1/3 to 3 x the expected: a wrong or unset camera_height), then the same from 3 x the
    # expected (a camera far lower than camera_height), kept while tracking
    tape_width_search: bool = True
    # x, y, width, height [px]; width/height 0 = to the edge
    roi: tuple[int, int, int, int] = (0, 0, 0, 0)
    # pyramid levels processed below full resolution (0..3); -1 = auto
    downsample: int = -1
    smoothing_sigma: float = 1.0       # Gaussian sigma [px at the processing resolution]; 0 = off
    background_kernel_factor: float = 3.0  # flattening square = this x tape width
    normalize_illumination: bool = True    # divide the flattened contrast by the local floor level
    # oriented line filters before thresholding (heavy floor texture; +0.5 ms)
    line_filter: bool = False
    # > 0: fixed threshold on the flattened contrast [0..255]; 0 = automatic
    threshold: float = 0.0
    # automatic threshold >= background median + this x noise sigma
    noise_factor: float = 4.0
    min_contrast: float = 8.0          # automatic threshold never below this [levels]
    # shortest accepted tape support [px]; 0 = auto (5 tape widths, 2.5-5 in small images)
    min_length_px: float = 0.0
    min_confidence: float = 0.5        # below: no line
    forward_direction: float = 0.0     # [rad] first-frame direction of travel, within +-90 deg
    # [s] after this long without a line the direction is re-initialised
    continuity_timeout: float = 1.0
    # [rad] a candidate within this (and max_jump_rho) of the previous line is "continuous"
    max_jump_theta: float = 0.5
    max_jump_rho: float = 0.3          # [image-plane units]
    # True: theta continuous (may leave [-pi, pi)); False: wrapped
    unwrap_theta: bool = False
    max_candidates: int = 8            # components examined per frame (largest first)

    def __post_init__(self) -> None:
        def check(ok: bool, msg: str) -> None:
            if not ok:
                raise ValueError(msg)

        check(self.polarity in POLARITIES,
              f"polarity must be one of {POLARITIES}, got {self.polarity!r}")
        check(self.color_channel in CHANNELS,
              f"color_channel must be one of {CHANNELS}, got {self.color_channel!r}")
        for name in ("tape_width_m", "camera_height", "tape_width_px", "smoothing_sigma",
                     "background_kernel_factor",
                     "threshold", "noise_factor", "min_contrast", "min_length_px",
                     "min_confidence",
                     "forward_direction", "continuity_timeout", "max_jump_theta", "max_jump_rho"):
            value = getattr(self, name)
            check(isinstance(value, (int, float)) and math.isfinite(value),
                  f"{name} must be finite, got {value!r}")
        check(0.001 <= self.tape_width_m <= 1.0,
              f"tape_width_m must be in [0.001, 1], got {self.tape_width_m}")
        check(0.01 <= self.camera_height <= 100.0,
              f"camera_height must be in [0.01, 100], got {self.camera_height}")
        check(self.tape_width_px == 0.0 or 1.0 <= self.tape_width_px <= 200.0,
              "tape_width_px must be 0 (from tape_width_m) or in [1, 200], "
              f"got {self.tape_width_px}")
        check(-1 <= self.downsample <= 3,
              f"downsample must be -1 (auto) or in [0, 3], got {self.downsample}")
        check(0.0 <= self.smoothing_sigma <= 10.0,
              f"smoothing_sigma must be in [0, 10], got {self.smoothing_sigma}")
        check(1.5 <= self.background_kernel_factor <= 20.0,
              "background_kernel_factor must be in [1.5, 20], "
              f"got {self.background_kernel_factor}")
        check(0.0 <= self.threshold <= 255.0,
              f"threshold must be in [0, 255], got {self.threshold}")
        check(0.0 <= self.noise_factor <= 20.0,
              f"noise_factor must be in [0, 20], got {self.noise_factor}")
        check(0.0 <= self.min_contrast <= 255.0,
              f"min_contrast must be in [0, 255], got {self.min_contrast}")
        check(self.min_length_px == 0.0 or 2.0 <= self.min_length_px <= 10000.0,
              "min_length_px must be 0 (5 tape widths) or in [2, 10000], "
              f"got {self.min_length_px}")
        check(0.0 <= self.min_confidence <= 1.0,
              f"min_confidence must be in [0, 1], got {self.min_confidence}")
        check(self.continuity_timeout >= 0.0,
              f"continuity_timeout must be >= 0, got {self.continuity_timeout}")
        check(0.0 < self.max_jump_theta <= math.pi,
              f"max_jump_theta must be in (0, pi], got {self.max_jump_theta}")
        check(self.max_jump_rho > 0.0, f"max_jump_rho must be > 0, got {self.max_jump_rho}")
        check(1 <= self.max_candidates <= 64,
              f"max_candidates must be in [1, 64], got {self.max_candidates}")
        check(len(self.roi) == 4 and all(int(v) == v and v >= 0 for v in self.roi),
              f"roi must be 4 non-negative integers (x, y, width, height), got {self.roi!r}")

    def tape_width_in_pixels(self, intrinsics: CameraIntrinsics) -> float:
        """Return the tape width [px]: tape_width_px, or tape_width_m seen from camera_height."""
        if self.tape_width_px > 0.0:
            return float(self.tape_width_px)
        focal = 0.5 * (intrinsics.fx + intrinsics.fy)
        return float(np.clip(focal * self.tape_width_m / self.camera_height, 1.0, 200.0))

    def roi_in(self, width: int, height: int) -> tuple[int, int, int, int]:
        """ROI clipped to a width x height image: (x0, y0, x1, y1), x1/y1 exclusive."""
        x, y, w, h = (int(v) for v in self.roi)
        x1 = width if w == 0 else min(width, x + w)
        y1 = height if h == 0 else min(height, y + h)
        return min(x, width), min(y, height), x1, y1


@dataclass(frozen=True)
class LineMeasurement:
    """One frame's result. rho/theta are NaN and confidence 0 when no line was found."""

    found: bool
    rho: float = math.nan              # image-plane units (1/focal length)
    theta: float = math.nan            # [rad]
    confidence: float = 0.0
    reason: str = ""                   # why no line (empty when found)
    # diagnostics
    # along travel, distorted pixels
    endpoints_px: tuple[tuple[float, float], tuple[float, float]] | None = None
    support_px: float = 0.0            # tape length covered by pixels [px]
    coverage: float = 0.0              # support / visible chord
    contrast_to_noise: float = 0.0
    residual_px: float = 0.0           # weighted rms distance of the inliers to the line [px]
    inliers: int = 0
    threshold: float = 0.0             # used on the flattened contrast [levels]
    candidates: int = 0
    # the tape's polarity in the contrast channel ("dark" / "light")
    polarity: str = ""
    # contrast channel: "gray", "red", ..., "chroma1", "chroma2", "colour"
    channel: str = ""
    # fraction of cross-sections with both tape edges at a plausible width
    edge_pairs: float = 0.0
    width_px: float = 0.0              # measured tape width (median of the cross-sections) [px]
    hypotheses: int = 0                # (channel, polarity) pairs examined
    features: tuple[float, ...] = ()   # evidence behind the confidence (_FEATURES order)

    @staticmethod
    def none(reason: str, **diag) -> "LineMeasurement":
        return LineMeasurement(False, reason=reason, **diag)


@dataclass
class _Candidate:
    centre: np.ndarray                 # point on the line, undistorted full-res px
    direction: np.ndarray              # unit vector (sign arbitrary)
    support: float                     # px


# Points are C-contiguous N x 2 float64 arrays. numpy's loops over their 2-long rows cost ~5x
# the arithmetic, so the helpers below do the same operations through a complex128 view (one
# number per point: its parts are added and subtracted independently, bit for bit the same).
def _minus(pts: np.ndarray, c: np.ndarray | tuple) -> np.ndarray:
    """Return ``pts - c`` (N x 2 minus a point)."""
    # pts.view: N x 1 complex; the difference's view: N x 2 again
    return (pts.view(np.complex128) - complex(c[0], c[1])).view(np.float64)


def _column_sums(pts: np.ndarray) -> np.ndarray:
    """
    Return ``pts.sum(axis=0)``.

    numpy sums an N x 2 array's columns row after row (not pairwise), as the running sum does.
    """
    total = np.cumsum(pts.view(np.complex128).ravel())[-1]
    return np.array([total.real, total.imag])


def _weighted_axis(pts: np.ndarray, w: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """
    Weighted total least squares line.

    Centroid, unit direction, rms perpendicular distance (principal axis of the 2x2 scatter
    matrix, in closed form), and the points relative to the centroid.
    """
    if w is None:
        n = len(pts)
        c = _column_sums(pts) / n     # = pts.mean(axis=0), without its overhead
        d = _minus(pts, c)
        dx, dy = d[:, 0], d[:, 1]
        sxx, syy, sxy = (dx @ dx) / n, (dy @ dy) / n, (dx @ dy) / n
    else:
        sw = w.sum()
        c = (w @ pts) / sw
        d = _minus(pts, c)
        dx, dy = d[:, 0], d[:, 1]
        wd0, wd1 = w * dx, w * dy
        sxx, syy, sxy = (wd0 @ dx) / sw, (wd1 @ dy) / sw, (wd0 @ dy) / sw
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    half_trace, root = 0.5 * (sxx + syy), math.hypot(0.5 * (sxx - syy), sxy)
    return (c, np.array([math.cos(angle), math.sin(angle)]),
            math.sqrt(max(half_trace - root, 0.0)), d)


def _support_and_extent(proj: np.ndarray, bin_px: float) -> tuple[float, float, float]:
    """Length covered by points (occupied bins x bin size) and the extreme projections."""
    lo, hi = float(proj.min()), float(proj.max())
    occupied = np.count_nonzero(np.bincount(((proj - lo) * (1.0 / bin_px)).astype(np.int64)))
    return occupied * bin_px, lo, hi


def _straight_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Least-squares y = a + b x: (a, b, residuals); np.polyfit's result, 10x cheaper."""
    xm, ym = x.mean(), y.mean()
    dx = x - xm
    sxx = float(dx @ dx)
    b = float(dx @ (y - ym)) / sxx if sxx > 0.0 else 0.0
    a = float(ym - b * xm)
    return a, b, y - (a + b * x)


def _chord_length(centre: np.ndarray, direction: np.ndarray,
                  box: tuple[float, float, float, float]) -> float:
    """
    Length of the infinite line (centre, direction) inside the box (x0, y0, x1, y1).

    Liang-Barsky clipping.
    """
    t0, t1 = -1e9, 1e9
    for p, dp, lo, hi in ((centre[0], direction[0], box[0], box[2]),
                          (centre[1], direction[1], box[1], box[3])):
        if abs(dp) < 1e-12:
            if p < lo or p > hi:
                return 0.0
            continue
        a, b = (lo - p) / dp, (hi - p) / dp
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return max(0.0, t1 - t0)


def _row_nanmedian(a: np.ndarray, n: np.ndarray | None = None) -> np.ndarray:
    """
    Median of each row ignoring NaNs (NaN for an all-NaN row); ``n``: its numbers of non-NaNs.

    np.nanmedian is 20x slower on small rows.
    """
    srt = np.sort(a, axis=1)                 # NaNs last
    if n is None:
        n = np.count_nonzero(~np.isnan(a), axis=1)
    rows = np.arange(len(a))
    lo = srt[rows, np.maximum(n - 1, 0) // 2]
    hi = srt[rows, np.maximum(n, 1) // 2 - (n == 0)]
    return np.where(n > 0, 0.5 * (lo + hi), np.nan)


def _quantiles(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """
    Quantiles q of a 1-D float array without NaNs, equal to np.quantile(a, q) ("linear").

    The same index arithmetic and interpolation as numpy's, on one sort, at a fraction of the
    cost of np.quantile's generic machinery.
    """
    n = len(a)
    virtual = (n - 1) * q
    prev = np.floor(virtual)
    nxt = prev + 1
    above = virtual >= n - 1
    prev[above] = -1
    nxt[above] = -1
    prev, nxt = prev.astype(np.intp), nxt.astype(np.intp)
    srt = np.sort(a)
    lo, hi = srt[prev], srt[nxt]
    t = virtual - prev
    diff = hi - lo
    out = lo + diff * t
    np.subtract(hi, diff * (1 - t), out=out, where=t >= 0.5)
    return out


def _median(a: np.ndarray) -> float:
    """
    Median of a non-empty 1-D array, equal to float(np.median(a)) (NaN if one is NaN).

    np.median's generic machinery costs ~10x more than the arithmetic on the small arrays here.
    """
    n = len(a)
    m = n // 2
    if n % 2:
        part = np.partition(a, (m, n - 1))
        value = part[m]
    else:
        part = np.partition(a, (m - 1, m, n - 1))
        if a.dtype.kind in "biu":   # np.mean sums integers as float64
            value = 0.5 * (float(part[m - 1]) + float(part[m]))
        else:                       # and floats in their own dtype
            value = 0.5 * (part[m - 1] + part[m])
    return math.nan if np.isnan(part[-1]) else float(value)


def _catmull_rom(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Catmull-Rom interpolation of the 4 samples on the last axis of ``p`` at fraction t."""
    p0, p1, p2, p3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    return p1 + 0.5 * t * (p2 - p0 + t * (2 * p0 - 5 * p1 + 4 * p2 - p3
                                          + t * (3 * (p1 - p2) + p3 - p0)))


def undistortion_table(intr: CameraIntrinsics, us: np.ndarray, vs: np.ndarray,
                       step: int = 16) -> np.ndarray:
    """
    Undistorted pixel coordinates of the pixel grid us x vs (len(vs) x len(us) x 2, float32).

    Exact (cv2.undistortPoints) on a grid every ``step`` px, bicubic in between: the lens map is
    smooth, and 0.1 M exact points would cost seconds at 1280x720.
    """
    gu = np.arange(-step, intr.width + 3 * step, step, dtype=np.float64)
    gv = np.arange(-step, intr.height + 3 * step, step, dtype=np.float64)
    uu, vv = np.meshgrid(gu, gv)
    n = intr.pixels_to_normalized(np.column_stack((uu.ravel(), vv.ravel())))
    disp = np.stack((intr.fx * n[:, 0] + intr.cx - uu.ravel(),
                     intr.fy * n[:, 1] + intr.cy - vv.ravel()),
                    axis=-1).reshape(len(gv), len(gu), 2)
    fu = (us + step) / step
    iu = np.floor(fu).astype(np.int64)
    fv = (vs + step) / step
    iv = np.floor(fv).astype(np.int64)
    rows = _catmull_rom(np.stack([disp[:, iu + k - 1, :] for k in range(4)], axis=-1),
                        (fu - iu)[None, :, None])
    table = _catmull_rom(np.stack([rows[iv + k - 1] for k in range(4)], axis=-1),
                         (fv - iv)[:, None, None])
    return (table + np.stack(np.meshgrid(us, vs), axis=-1)).astype(np.float32)


@dataclass
class _Plan:
    """Per-camera (and per-configuration) work, prepared when the CameraInfo arrives."""

    key: tuple
    width_px: float                    # expected tape width [full-resolution px]
    scale: int                         # processing pixel = scale full-resolution pixels
    levels: int
    kernel: np.ndarray                 # background flattening square
    min_length_px: float
    roi: tuple[int, int, int, int]     # x0, y0, x1, y1
    lut: np.ndarray | None             # processing pixel (row, col) -> undistorted full-res px
    ideal: CameraIntrinsics
    roi_corners: np.ndarray            # the ROI's 4 corners, undistorted full-res px


@dataclass(frozen=True)
class _Beside:
    """A line found already, beside which a look searches for a tape at least ``width`` wide."""

    width: float                       # [px]
    centre: np.ndarray                 # the line's, undistorted full-res px
    direction: np.ndarray
    colour: bool = False               # the chroma hypotheses too


@dataclass(frozen=True)
class _Hypothesis:
    """A contrast channel and the tape's polarity in it."""

    # gray, red, green, blue, chroma1, chroma2, colour (projection)
    channel: str
    polarity: str                      # dark / light
    projection: tuple[float, ...] = ()  # colour: weights of the channels (image order) and offset


@dataclass
class _Front:
    """A hypothesis after its cheap stages."""

    score: float   # the longest support its components could give [px] (ranks hypotheses)
    back: Callable[[list], "_Found | LineMeasurement"]  # its expensive stages (runners_up list)


@dataclass
class _Found:
    """One hypothesis's line, before the direction of travel is resolved."""

    hyp: _Hypothesis
    centre: np.ndarray
    direction: np.ndarray
    proj: np.ndarray                   # inliers' positions along the line [px]
    support: float
    confidence: float
    diag: dict
    # colour frames: samples (tape colour, floor colour) when first asked (most frames never ask)
    colour_sampler: Callable[[], tuple | None] | None = None
    # whether a parallel line of the same width and contrast runs beside it, or a grid of them
    # crosses it (new lines only)
    twin_check: Callable[[], bool] | None = None
    twin: bool | None = None
    # a convincing line that ends inside the image: its hypothesis's other candidates, to finish
    # when a longer line is looked for, as (support, finish)
    alternatives: list = field(default_factory=list)

    @property
    def profile_colours(self) -> tuple | None:
        """(tape colour, floor colour) on colour frames, else None."""
        return None if self.colour_sampler is None else self.colour_sampler()

    def has_twin(self) -> bool:
        """Whether it has a parallel twin or crosses a grid: floor structure (checked once)."""
        if self.twin is None:
            self.twin = self.twin_check is not None and self.twin_check()
        return self.twin


class _FrameImages:
    """
    The frame's processing-resolution contrast channels, computed on demand.

    ``pyramid`` (shared by the plans of one frame: the width search's second pass) keeps the
    reduced, unsmoothed images per pyramid level, so a coarser plan continues from them, and the
    contrast channels per level, which a plan of the same level reuses.
    """

    # in RGB order
    _CHROMA = {"chroma1": (0.5, -0.5, 0.0, 128.0), "chroma2": (0.25, 0.25, -0.5, 128.0)}

    def __init__(self, image: np.ndarray, order: str, plan: _Plan, sigma: float,
                 pyramid: dict | None = None) -> None:
        self.image = image
        self.order = order
        self.plan = plan
        self.sigma = sigma
        self.colour = image.ndim == 3
        self._pyramid: dict = {} if pyramid is None else pyramid

    def _reduce(self, name: str, img: np.ndarray) -> np.ndarray | list[np.ndarray]:
        """
        ``img`` (the full-resolution image called ``name``) cropped and reduced for the plan.

        A colour image comes as its planes: OpenCV's 3-channel pyrDown is ~2x slower than three
        1-channel ones (same values).
        """
        levels = self.plan.levels
        pyramid = self._pyramid
        key = (name, self.plan.roi)
        colour = img.ndim == 3
        level = max((k for k in range(levels + 1) if (key, k) in pyramid), default=-1)
        if level < 0:
            x0, y0, x1, y1 = self.plan.roi
            crop = img[y0:y1, x0:x1]
            level, pyramid[key, 0] = 0, (list(cv2.split(crop)) if colour else crop)
        out = pyramid[key, level]
        while level < levels:
            level += 1
            out = [cv2.pyrDown(c) for c in out] if colour else cv2.pyrDown(out)
            pyramid[key, level] = out
        return out

    def _smooth(self, img: np.ndarray) -> np.ndarray:
        return cv2.GaussianBlur(img, (0, 0), self.sigma) if self.sigma > 0 else img

    def planes(self) -> list[np.ndarray]:
        """Colour frame's planes at the processing resolution, unsmoothed, in image order."""
        return self._reduce("rgb", self.image)

    def rgb(self) -> np.ndarray:
        """Colour frame at the processing resolution, unsmoothed, channels in image order."""
        key = ("rgb merged", self.plan.roi, self.plan.levels)
        if key not in self._pyramid:
            x0, y0, x1, y1 = self.plan.roi
            self._pyramid[key] = (self.image[y0:y1, x0:x1] if self.plan.levels == 0
                                  else cv2.merge(self.planes()))
        return self._pyramid[key]

    def _chroma(self, channel: str, planes: list[np.ndarray] | None = None) -> np.ndarray:
        """
        Return a chroma channel: the weighted planes, rounded half to even (cv2.transform's).

        ``planes``: the colour planes in image order (default: the processing resolution's).
        With these weights every product and partial sum is a multiple of 1/4 below 1024, exact
        in float32 in any order, so two cv2.addWeighted give cv2.transform's values bit for bit
        (its 3-to-1 channel loop is 4-10x slower).
        """
        planes = self.planes() if planes is None else planes
        r, g, b = (planes[self.order.index(c)] for c in "rgb")
        wr, wg, wb, offset = self._CHROMA[channel]
        rg = cv2.addWeighted(r, wr, g, wg, offset, dtype=cv2.CV_32F)
        return cv2.addWeighted(rg, 1.0, b, wb, 0.0, dtype=cv2.CV_8U)

    def full(self, hyp: _Hypothesis) -> np.ndarray | None:
        """Full-resolution single channel (grey or one colour), None for the derived ones."""
        if not self.colour:
            return self.image
        if hyp.channel == "gray":
            if "full_gray" not in self._pyramid:
                code = cv2.COLOR_RGB2GRAY if self.order == "rgb" else cv2.COLOR_BGR2GRAY
                self._pyramid["full_gray"] = cv2.cvtColor(self.image, code)
            return self._pyramid["full_gray"]
        if hyp.channel in ("red", "green", "blue"):
            return cv2.extractChannel(self.image, self.order.index(hyp.channel[0]))
        return None

    def full_channel(self, hyp: _Hypothesis, box: tuple[int, int, int, int]
                     ) -> np.ndarray:
        """
        Return the hypothesis's channel at full resolution in ``box`` (x0, y0, x1, y1), unsmoothed.

        The derived channels (chroma, colour projection) are computed in the box only.
        """
        x0, y0, x1, y1 = box
        img = self.full(hyp)
        if img is not None:
            return img[y0:y1, x0:x1]
        crop = self.image[y0:y1, x0:x1]
        if hyp.channel in self._CHROMA:
            return self._chroma(hyp.channel, list(cv2.split(crop)))
        return cv2.transform(crop, np.array([hyp.projection], np.float32))

    def get(self, hyp: _Hypothesis) -> np.ndarray:
        key = ("channel", hyp.channel, hyp.projection, self.plan.roi, self.plan.levels)
        if key in self._pyramid:
            return self._pyramid[key]
        img = self.image
        if not self.colour or hyp.channel in ("gray", "red", "green", "blue"):
            if self.colour:
                img = self.full(hyp)
            out = self._smooth(self._reduce(hyp.channel, img))
        elif hyp.channel in self._CHROMA:
            out = self._smooth(self._chroma(hyp.channel))
        else:   # colour: a projection (weights in image order)
            m = np.array([hyp.projection], np.float32)
            out = self._smooth(cv2.transform(self.rgb(), m))
        self._pyramid[key] = out
        return out


class _Pass(NamedTuple):
    """One detection pass: its measurement, and what the width search and tracking need of it."""

    measurement: LineMeasurement
    measured_by: _Hypothesis | None = None   # hypothesis of its most confident line examined
    # (rho, theta unwrapped, hypothesis) of a reported line: the tracking state it leaves once
    # the width search accepts it
    track: tuple[float, float, _Hypothesis] | None = None


def _undistorted_pixels(intr: CameraIntrinsics, uv: np.ndarray) -> np.ndarray:
    """Map the (distorted) pixels ``uv`` (N x 2) into the undistorted image lines are fitted in."""
    if not intr.has_distortion:
        return uv
    n = intr.pixels_to_normalized(uv)
    return np.column_stack((n[:, 0] * intr.fx + intr.cx, n[:, 1] * intr.fy + intr.cy))


def _on_line(cand: _Candidate, line: _Beside, distance: float) -> bool:
    """Whether the candidate runs along ``line``: within ``distance`` [px] and _ON_LINE."""
    normal = np.array([-line.direction[1], line.direction[0]])
    return (abs(float((cand.centre - line.centre) @ normal)) <= distance
            and abs(float(cand.direction @ normal)) <= math.sin(_ON_LINE))


@dataclass
class _Search:
    """One pass's search over the hypotheses: the best line so far and what is left to try."""

    best: _Found | None = None
    first_failure: LineMeasurement | None = None
    tried: int = 0
    # (support, finish) of the candidates after each hypothesis's choice
    runners_up: list = field(default_factory=list)
    lines: list = field(default_factory=list)   # every line examined (_Found)
    new_line: bool = True   # no tracked line: a line with a parallel twin convinces no one
    # tracking: whether a line continues the tracked one; such a line ends the search with
    # min_confidence (the configured one) instead of _GOOD_ENOUGH
    continues: Callable[[_Found], bool] | None = None
    min_confidence: float = 0.0
    # (line, whether it continues the tracked one): done is asked several times per line
    _continuing: tuple[_Found, bool] | None = None

    @property
    def done(self) -> bool:
        """Whether a convincing line ends the search."""
        best = self.best
        if best is None:
            return False
        if best.confidence >= _GOOD_ENOUGH:
            return not (self.new_line and best.has_twin())
        if self.continues is None or best.confidence < self.min_confidence:
            return False
        if self._continuing is None or self._continuing[0] is not best:
            self._continuing = (best, self.continues(best))
        return self._continuing[1]

    def consider(self, found: _Found | LineMeasurement) -> bool:
        """Keep ``found`` if it is the best line so far (or the first failure); return done."""
        if isinstance(found, LineMeasurement):
            self.first_failure = self.first_failure or found
            return self.done
        self.lines.append(found)
        if self.best is None or found.confidence > self.best.confidence:
            self.best = found
        return self.done


class LineDetector:
    """Detects the dominant tape line and tracks its direction of travel frame to frame."""

    def __init__(self, config: DetectorConfig = DetectorConfig()) -> None:
        self._config = config
        self._plan: _Plan | None = None
        self._intrinsics: CameraIntrinsics | None = None
        self._luts: dict[tuple, np.ndarray] = {}
        self._width_plans: dict[int, _Plan] = {}  # tape_width_search: per width bucket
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
        self._hyp: _Hypothesis | None = None     # channel / polarity of the tracked tape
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
                   base: _Plan | None = None) -> _Plan:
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
            # (contiguous: _to_undistorted indexes it flat)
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
            corners = _undistorted_pixels(intrinsics, np.array(
                [[x0, y0], [x1 - 1, y0], [x0, y1 - 1], [x1 - 1, y1 - 1]], float))
        return _Plan(key, width, scale, levels, kernel, min_length, roi, lut, ideal, corners)

    def _width_plan(self, width: float) -> _Plan:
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

    def _hypotheses(self, frame: _FrameImages) -> list[_Hypothesis]:
        """(channel, polarity) pairs in the order they are tried; the tracked one first."""
        cfg = self._config
        polarities = ("dark", "light") if cfg.polarity == "auto" else (cfg.polarity,)
        if not frame.colour:
            channels: tuple[str, ...] = ("gray",)
        elif cfg.color_channel == "auto":
            channels = ("gray", "chroma1", "chroma2")
        else:
            channels = (cfg.color_channel,)
        hyps = [_Hypothesis(c, p) for c in channels for p in polarities]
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
        stands out more from its floor (contrast-to-noise) and is as confident, or _GOOD_ENOUGH.
        It searches from the tracking state ``before`` the frame; ``found``'s is restored if the
        rung's line does not win.
        """
        narrow = self._tracking_state()
        self._prev_rho, self._prev_theta, self._hyp, self._learned_width = before
        wide = self._width_plan(_WIDE_RUNG * self._plan.width_px)
        min_width = _WIDER * max(found.width_px, 1.0)
        ends = _undistorted_pixels(intr, np.array(found.endpoints_px, float))
        along = ends[1] - ends[0]
        beside = _Beside(min_width, 0.5 * (ends[0] + ends[1]),
                         along / max(float(np.hypot(*along)), 1e-9),
                         found.confidence < _WIDER_CHROMA_BELOW)
        wider, rung = self._look(wide, wide, image, order, intr, pyramid, _WIDTH_MIN_CONFIDENCE,
                                 beside)
        hypotheses = found.hypotheses + (rung if wider is None else wider).hypotheses
        if (wider is not None and wider.width_px > min_width
                and wider.features[_LOG_CNR] > found.features[_LOG_CNR]
                and wider.confidence >= min(found.confidence, _GOOD_ENOUGH)):
            return replace(wider, hypotheses=hypotheses)
        self._prev_rho, self._prev_theta, self._hyp, self._learned_width = narrow
        return replace(found, hypotheses=hypotheses)

    def _look(self, primary: _Plan, anchor: _Plan, image: np.ndarray, order: str,
              intr: CameraIntrinsics, pyramid: dict,
              min_confidence: float, beside: _Beside | None = None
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
        are done, if their best line is off its width: a line it confirms with _GOOD_ENOUGH
        (which would have ended a search at its own width) ends the first pass too, so the
        chroma hypotheses, runners-up and colour projection are not searched at a width that is
        not the tape's.
        """
        base = self._plan
        searching = self._config.tape_width_search
        looks: dict = {}    # (plan's width, hypothesis) -> (plan, second pass)

        def second_look(width: float, features: tuple, hyp: _Hypothesis | None
                        ) -> tuple[_Plan, _Pass] | None:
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

        def accepted(look: tuple[_Plan, _Pass] | None, need: float) -> bool:
            if look is None:
                return False
            plan, second = look[0], look[1].measurement
            return (second.found and second.confidence >= max(self._config.min_confidence, need)
                    and self._width_confirmed(second.width_px, plan.width_px,
                                              plan.width_px < primary.width_px))

        taken: list = []

        def early(found: _Found) -> _Pass | None:
            if found.diag["features"][_LOG_CNR] < _EARLY_LOG_CNR:
                return None
            look = second_look(found.diag["width_px"], found.diag["features"], found.hyp)
            if not accepted(look, max(_GOOD_ENOUGH, min_confidence)):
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

    def _report(self, result: _Pass) -> LineMeasurement:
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

    def _detect_at(self, plan: _Plan, image: np.ndarray, order: str, intr: CameraIntrinsics,
                   pyramid: dict, only: _Hypothesis | None = None,
                   second_look: Callable[[_Found], _Pass | None] | None = None,
                   beside: _Beside | None = None) -> _Pass:
        """:meth:`_detect` with another plan."""
        saved = self._plan
        self._plan = plan
        try:
            return self._detect(image, order, intr, pyramid, only, second_look, beside)
        finally:
            self._plan = saved

    def _detect(self, image: np.ndarray, order: str, intr: CameraIntrinsics, pyramid: dict,
                only: _Hypothesis | None = None,
                second_look: Callable[[_Found], _Pass | None] | None = None,
                beside: _Beside | None = None) -> _Pass:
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
            return _Pass(LineMeasurement.none(f"region of interest {cfg.roi} leaves "
                                              f"{max(x1 - x0, 0)}x{max(y1 - y0, 0)} px"))
        frame = _FrameImages(image, order, plan, cfg.smoothing_sigma, pyramid)
        search = _Search(new_line=self._prev_theta is None)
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
        screened: list[tuple[float, int, _Front]] = []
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
                return _Pass(LineMeasurement.none(
                    "a parallel line of the same width and contrast beside it, or a grid of "
                    "them crossing it: floor structure (grout, seams), not tape",
                    **dict(twin.diag, hypotheses=tried)), twin.hyp)
        if best is None:
            failure = first_failure or LineMeasurement.none("no line")
            return _Pass(replace(failure, hypotheses=tried))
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
        endpoints = self._to_distorted(np.array([p_start, p_end]), intr)
        diag.update(endpoints_px=(tuple(endpoints[0]), tuple(endpoints[1])))
        if best.support < plan.min_length_px:
            return _Pass(LineMeasurement.none(
                f"tape support {best.support:.0f} px < min_length_px", **diag), best.hyp)
        if best.confidence < cfg.min_confidence:
            return _Pass(LineMeasurement.none(
                f"confidence {best.confidence:.2f} < min_confidence", **diag), best.hyp)
        out_theta = theta if cfg.unwrap_theta else wrap_angle(theta)
        return _Pass(LineMeasurement(True, rho, out_theta, best.confidence, **diag), best.hyp,
                     (rho, theta, best.hyp))

    def _precise_line(self, frame: _FrameImages, line: _Found,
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
        noise = 1.4826 * _median(np.abs(np.concatenate((prof[:, :7] - left[:, None],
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
        a, b, resid = _straight_fit(x, off)
        keep = np.abs(resid) <= 3.0 * 1.4826 * _median(np.abs(resid)) + 1e-9
        if not keep.all() and np.count_nonzero(keep) >= _PRECISE_MIN_SECTIONS:
            x, off = x[keep], off[keep]     # without the sections 3 MADs off
            a, b, resid = _straight_fit(x, off)
        # the centres' own scatter must make the direction at least twice as certain (a worn
        # edge or a noisy channel moves them)
        scatter = 1.4826 * _median(np.abs(resid))
        span = float(x.max() - x.min())
        if (span <= 0.0 or _PRECISE_GAIN * scatter * math.sqrt(12.0 / len(x)) / span > uncertainty
                or max(abs(a + b * lo), abs(a + b * hi)) > 0.25 * w):
            return None
        normal = np.array([-direction[1], direction[0]])
        new_dir = direction + b * normal
        return centre + a * normal, new_dir / np.linalg.norm(new_dir)

    @staticmethod
    def _longer_line(search: _Search, unbacked: list[_Front],
                     min_confidence: float) -> _Found | None:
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

        def prefer(found: _Found | LineMeasurement, examined: bool = False) -> None:
            nonlocal longer
            need = _LONGER * (best if longer is None else longer).support
            if (isinstance(found, _Found) and found.confidence >= min_confidence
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

    def _project(self, frame: _FrameImages, search: _Search,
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
        hyp = _Hypothesis("colour", "dark",
                          tuple(float(v) for v in u) + (float(192.0 - u @ floor),))
        search.tried += 1
        found = self._detect_in(frame, hyp, intr, [])
        # fitted to the best line's own colours, the projection must show a tape's width: not
        # the narrowest the sections measure (their core), which is a grout line or a seam
        if (not isinstance(found, LineMeasurement)
                and found.diag["width_px"] >= _PROJECTION_MIN_WIDTH * self._plan.width_px):
            search.consider(found)

    def _detect_in(self, frame: _FrameImages, hyp: _Hypothesis, intr: CameraIntrinsics,
                   runners_up: list) -> _Found | LineMeasurement:
        """
        Find the line of one hypothesis (or why there is none), with a calibrated confidence.

        Its next longest candidates are appended to ``runners_up`` as (support, finish): the
        caller finishes the longest of them when no hypothesis gave a convincing line.
        """
        front = self._front(frame, hyp, intr)
        return front if isinstance(front, LineMeasurement) else front.back(runners_up)

    def _front(self, frame: _FrameImages, hyp: _Hypothesis, intr: CameraIntrinsics,
               beside: _Beside | None = None) -> _Front | LineMeasurement:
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
        pts = self._to_undistorted(nz, flat, plan)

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
        return _Front(max((b for _, b in comps), default=0.0),
                      lambda runners_up: self._back(frame, hyp, intr, runners_up, comps, pts,
                                                    weights, detect, img, values, median, noise,
                                                    min_area, diag, beside))

    def _back(self, frame: _FrameImages, hyp: _Hypothesis, intr: CameraIntrinsics,
              runners_up: list, comps: list, pts: np.ndarray, weights: np.ndarray,
              detect: np.ndarray, img: np.ndarray, values: np.ndarray, median: float,
              noise: float, min_area: float, diag: dict,
              beside: _Beside | None = None) -> _Found | LineMeasurement:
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
            for cand in self._fit_candidates(comp, half_band, scale, int(min_area)):
                if beside is not None and _on_line(cand, beside, 0.25 * beside.width + scale):
                    continue
                if cand.support >= plan.min_length_px:
                    candidates.append(cand)
                    if cand.support > longest[0]:
                        longest = sorted(longest[1:] + [cand.support])
        diag = dict(diag, candidates=len(candidates))
        if not candidates:
            return LineMeasurement.none("no elongated component", **diag)
        chosen = self._choose(candidates)

        def finish(cand: _Candidate) -> _Found | LineMeasurement:
            return self._refine(cand, pts, weights, half_band, detect, values, median, noise,
                                frame, hyp, img, intr, dict(diag))

        found = finish(chosen)
        others = sorted((c for c in candidates if c is not chosen),
                        key=lambda c: -c.support)[:_RUNNERS_UP]
        if isinstance(found, LineMeasurement) or found.confidence < _GOOD_ENOUGH:
            runners_up.extend((c.support, lambda c=c: finish(c)) for c in others)
        elif found.diag["coverage"] < _PARTIAL_COVERAGE:
            found.alternatives = [(c.support, lambda c=c: finish(c)) for c in others]
        return found

    def _refine(self, chosen: _Candidate, pts: np.ndarray, weights: np.ndarray, half_band: float,
                detect: np.ndarray, values: np.ndarray, median: float, noise: float,
                frame: _FrameImages, hyp: _Hypothesis, img: np.ndarray, intr: CameraIntrinsics,
                diag: dict) -> _Found | LineMeasurement:
        """Sub-pixel fit on all mask pixels near a candidate (collinear pieces included)."""
        plan = self._plan
        x0, y0, x1, y1 = plan.roi
        centre, direction = chosen.centre, chosen.direction
        band = 1.5 * half_band
        sel = None
        for _ in range(3):
            normal = np.array([-direction[1], direction[0]])
            dist = _minus(pts, centre) @ normal
            new_sel = np.abs(dist) <= band
            if sel is not None and np.array_equal(new_sel, sel):
                break   # the same points give the same line: a fixed point
            sel = new_sel
            inl = pts.compress(sel, axis=0)
            if len(inl) < 3:
                return LineMeasurement.none("refinement lost the line", **diag)
            new_centre, new_dir, rms, rel = _weighted_axis(inl, weights.compress(sel))
            if new_dir @ direction < 0:
                new_dir = -new_dir
            centre, direction = new_centre, new_dir
        proj = rel @ direction   # rel = inl - centre
        keep = self._same_tape(inl, rel, proj, direction, (chosen.centre - centre) @ direction,
                               plan.width_px)
        if keep is not None:
            inl = inl.compress(keep, axis=0)
            centre, direction, rms, rel = _weighted_axis(inl, weights.compress(sel).compress(keep))
            if direction @ chosen.direction < 0:
                direction = -direction
            proj = rel @ direction
        support, lo, hi = _support_and_extent(proj, bin_px=float(plan.scale))
        box = (x0 - 0.5, y0 - 0.5, x1 - 0.5, y1 - 0.5)
        chord = max(_chord_length(centre, direction, box), support)
        coverage = min(1.0, support / max(chord, 1e-9))
        contrast = _median(values.compress(sel)) - median   # values: detect at the points
        cnr = contrast / noise
        evidence, colours = self._evidence(frame, hyp, img, centre, direction, proj, lo, hi,
                                           intr)
        features = dict(evidence, log_length=math.log(max(support, 1.0) / plan.width_px),
                        coverage=coverage)
        z = _CALIBRATION[0] + sum(wt * features[name] for wt,
                                  name in zip(_CALIBRATION[1:], _FEATURES))
        confidence = float(1.0 / (1.0 + math.exp(-min(max(z, -50.0), 50.0))))
        diag.update(support_px=support, coverage=coverage, contrast_to_noise=cnr, residual_px=rms,
                    inliers=len(inl), edge_pairs=evidence["edge_pairs"],
                    width_px=evidence["width"],
                    features=tuple(features[name] for name in _FEATURES))
        if self.evidence_hook is not None:
            self.evidence_hook(centre, direction, diag["features"])
        return _Found(hyp, centre, direction, proj, support, confidence, diag, colours,
                      lambda: self._has_parallel_twin(plan, detect, centre, direction, lo, hi,
                                                      intr))

    @staticmethod
    def _same_tape(inl: np.ndarray, rel: np.ndarray, proj: np.ndarray, direction: np.ndarray,
                   anchor: float, width: float) -> np.ndarray | None:
        """
        Return which of the fit's points to keep: None for all, else a mask.

        The band along the fitted line is cut into pieces at gaps longer than _PIECE_GAP widths.
        The piece of the chosen candidate stays; another stays only if it is a stretch of the same
        tape beyond an occluder (long, parallel, centred on the line). A crossing tape's or a
        shadow's tip far along the line would otherwise turn the fit about the tape.
        """
        # a gap longer than _PIECE_GAP widths leaves a bin half as long empty (most fits have none)
        bins = np.bincount(((proj - proj.min()) * (2.0 / (_PIECE_GAP * width))).astype(np.int64))
        if bins.all():
            return None
        order = np.argsort(proj, kind="stable")
        sorted_proj = proj[order]
        cuts = np.flatnonzero(np.diff(sorted_proj) > _PIECE_GAP * width) + 1
        if not len(cuts):
            return None
        starts, ends = np.r_[0, cuts], np.r_[cuts, len(proj)]
        near = np.argmin(np.maximum(sorted_proj[starts] - anchor, 0.0)
                         + np.maximum(anchor - sorted_proj[ends - 1], 0.0))
        normal = np.array([-direction[1], direction[0]])
        keep = np.ones(len(proj), bool)
        for k, (a, b) in enumerate(zip(starts, ends)):
            if k == near:
                continue
            idx = order[a:b]
            length = sorted_proj[b - 1] - sorted_proj[a]
            ok = length >= _PIECE_MIN_LENGTH * width and b - a >= 3
            if ok:
                _, piece_dir, piece_rms, _ = _weighted_axis(inl.take(idx, axis=0))
                # a short piece's own direction is uncertain: 3 standard errors of its fit
                spread = 3.0 * math.sqrt(12.0 / (b - a)) * piece_rms / length
                ok = (abs(piece_dir @ normal) <= math.sin(max(_PIECE_MAX_ANGLE, math.atan(spread)))
                      and abs(_median(rel.take(idx, axis=0) @ normal))
                      <= _PIECE_MAX_OFFSET * width)
            if not ok:
                keep[idx] = False
        return None if keep.all() else keep

    def _evidence(self, frame: _FrameImages, hyp: _Hypothesis, img: np.ndarray, centre: np.ndarray,
                  direction: np.ndarray, proj: np.ndarray, lo: float, hi: float,
                  intr: CameraIntrinsics) -> tuple[dict, tuple | None]:
        """
        Test cross-sections of the channel along the line for a tape of the expected width.

        At up to 24 positions where the line has tape pixels, 33 samples across (+-2 widths):
        the core (+-0.25 w) against both sides (1.1-2 w out). A tape has both edges (a shadow or
        a lighting step has one), the expected width (a seam or a grout line is narrower, a plank
        wider) and stays on the line; the sides' variation is the noise the contrast is judged by.
        """
        plan = self._plan
        w = plan.width_px
        k = int(min(max((hi - lo) / w, 4), 24))     # lo, hi: proj's extremes
        pos = _quantiles(proj, (np.arange(k) + 0.5) / k)
        t = np.arange(-16, 17) * (w / 8.0)
        # the k x 33 samples p = centre + pos * direction + t * normal, per coordinate
        px = (centre[0] + pos * direction[0])[:, None] + t * -direction[1]
        py = (centre[1] + pos * direction[1])[:, None] + t * direction[0]
        if intr.has_distortion:
            p = intr.normalized_to_pixels(np.column_stack((((px - intr.cx) / intr.fx).ravel(),
                                                           ((py - intr.cy) / intr.fy).ravel())))
            px, py = p[:, 0].reshape(k, len(t)), p[:, 1].reshape(k, len(t))
        x0, y0 = plan.roi[0], plan.roi[1]
        mx = ((px - x0) / plan.scale).astype(np.float32)
        my = ((py - y0) / plan.scale).astype(np.float32)
        full = frame.full(hyp)
        if full is not None:
            # full resolution: a seam or grout line keeps its narrow width (the processing
            # image's low-pass would widen it to the tape's)
            fx = px.astype(np.float32)
            fy = py.astype(np.float32)
            prof = cv2.remap(full, fx, fy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                             borderValue=0).astype(np.float32)
            x1, y1 = plan.roi[2], plan.roi[3]
            prof[(fx < x0) | (fx > x1 - 1) | (fy < y0) | (fy > y1 - 1)] = -1.0
        else:
            prof = cv2.remap(img.astype(np.float32), mx, my, cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_CONSTANT,
                             borderValue=-1000.0)
        prof[prof < 0.0] = np.nan      # outside the image
        inside_img = ~np.isnan(prof)
        # samples in the image: core, left and right side per section (reduceat sums from each
        # index to the next; every other sum is one of them)
        counts = np.add.reduceat(inside_img, (14, 19, 0, 8, 25), axis=1, dtype=np.intp)[:, ::2]
        okc, okl, okr = counts[:, 0] >= 3, counts[:, 1] >= 4, counts[:, 2] >= 4
        valid = okc & (okl | okr)
        none = dict(edge_pairs=0.0, log_cnr=math.log(0.1), width_dev=1.0, wander=0.5, width=0.0)
        if np.count_nonzero(valid) < 3:
            return none, None
        prof, okl, okr = prof.compress(valid, axis=0), okl[valid], okr[valid]
        inside_img = inside_img.compress(valid, axis=0)
        sign = 1.0 if hyp.polarity == "dark" else -1.0
        # the three segments' medians in one sort (the core padded with NaNs, which sort last)
        segments = np.full((len(prof), 3, 8), np.nan, np.float32)
        segments[:, 0, :5], segments[:, 1], segments[:, 2] = (prof[:, 14:19], prof[:, :8],
                                                              prof[:, 25:])
        medians = _row_nanmedian(segments.reshape(-1, 8), counts[valid].ravel()).reshape(-1, 3)
        core = medians[:, 0]
        left = np.where(okl, medians[:, 1], np.nan)
        right = np.where(okr, medians[:, 2], np.nan)
        both = okl & okr
        c_min = np.fmin(sign * (left - core), sign * (right - core))
        diff = (left - right)[both]
        sig_lr = (1.4826 * _median(np.abs(diff - _median(diff))) / math.sqrt(2.0)
                  if len(diff) >= 3 else 0.0)
        dev = np.concatenate((prof[:, :8] - left[:, None], prof[:, 25:] - right[:, None]), axis=1)
        dev = np.abs(dev[~np.isnan(dev)])
        sig_in = 1.4826 * _median(dev) if len(dev) else 0.0
        sigma = max(sig_lr, sig_in, 1.0)
        floor_level = np.where(both, 0.5 * (left + right), np.where(okl, left, right))
        half = 0.5 * (floor_level + core)
        with np.errstate(invalid="ignore"):
            inside = sign * (half[:, None] - prof) > 0
        # the runs of inside samples from the centre out (their running "and" summed)
        run_r = np.logical_and.accumulate(inside[:, 16:], axis=1).sum(axis=1)
        run_l = np.logical_and.accumulate(inside[:, 16::-1], axis=1).sum(axis=1)
        width = np.maximum(run_r + run_l - inside[:, 16], 0) * (w / 8.0)
        mid = 0.5 * (run_r - run_l) * (w / 8.0)
        # a section cut by the image border shows one edge only: its width is not measured
        pair = (c_min > 3.0 * sigma) & (((width >= 0.5 * w) & (width <= 2.0 * w)) | ~both)
        cnr = _median(c_min) / sigma
        full = pair & both
        if np.count_nonzero(full) >= 3:
            width_med = _median(width[full])
            width_dev = abs(math.log(max(width_med, 0.25 * w) / w))
            wander = _median(np.abs(mid[full])) / w
        elif np.count_nonzero(both) >= 3:
            width_med = _median(width[both])
            width_dev = abs(math.log(max(width_med, 0.25 * w) / w))
            wander = _median(np.abs(mid[both])) / w
        else:   # the tape runs along the image border: its width cannot be measured
            width_med, width_dev, wander = 0.0, 0.2, 0.1
        evidence = dict(edge_pairs=np.count_nonzero(pair) / len(pair),   # = float(pair.mean())
                        log_cnr=math.log(max(cnr, 0.1)),
                        width_dev=width_dev, wander=wander, width=width_med)
        if not frame.colour:
            return evidence, None
        memo: list = []

        def colours() -> tuple | None:
            if not memo:
                rgb = cv2.remap(frame.rgb(), mx, my, cv2.INTER_LINEAR).astype(np.float32)[valid]
                core_rgb = rgb[:, 14:19][inside_img[:, 14:19]]
                side_ok = np.concatenate((inside_img[:, :8], inside_img[:, 25:]), axis=1)
                side_rgb = np.concatenate((rgb[:, :8], rgb[:, 25:]), axis=1)[side_ok]
                memo.append((core_rgb.mean(axis=0), side_rgb.mean(axis=0))
                            if len(core_rgb) and len(side_rgb) else None)
            return memo[0]
        return evidence, colours

    @staticmethod
    def _has_parallel_twin(plan: _Plan, detect: np.ndarray, centre: np.ndarray,
                           direction: np.ndarray, lo: float, hi: float,
                           intr: CameraIntrinsics) -> bool:
        """
        Whether another line of about the same width and contrast runs parallel to this one.

        Or whether a grid of them crosses it (:meth:`_crosses_a_grid`, which uses the line's
        height and width measured here). Tile grout, plank seams and saw cuts come in families
        of parallel lines; a tape does not (a crossing tape is not parallel). The profile
        across the line is the flattened contrast's median over _TWIN_POSITIONS points along
        the line's extent, at offsets across the whole image in quarter widths; a peak of it at
        least _TWIN_GAP widths away, with >= _TWIN_CONTRAST of the line's height and a
        half-height width within _TWIN_WIDTH of the line's, is a twin.
        """
        w = plan.width_px
        normal = np.array([-direction[1], direction[0]])
        # offsets that reach the region of interest (its undistorted corners, with a margin)
        across = (plan.roi_corners - centre) @ normal
        step = w / 4.0
        margin = 0.1 * (across.max() - across.min()) + w
        t = np.arange(min(math.floor((across.min() - margin) / step), -2),
                      max(math.ceil((across.max() + margin) / step), 2) + 1) * step
        pos = lo + (np.arange(_TWIN_POSITIONS) + 0.5) / _TWIN_POSITIONS * (hi - lo)
        px = centre[0] + np.add.outer(pos * direction[0], t * normal[0])
        py = centre[1] + np.add.outer(pos * direction[1], t * normal[1])
        prof, inside = LineDetector._sample(plan, detect, px, py, intr)
        valid = np.count_nonzero(inside, axis=0) >= len(pos) // 2
        near = np.flatnonzero(np.abs(t) <= 0.5 * w)
        if not valid[near].any():
            return False
        prof[~inside] = np.nan
        level = np.full(len(t), np.nan)
        level[valid] = _row_nanmedian(prof[:, valid].T)
        main = int(near[0] + np.argmax(np.where(np.isnan(level[near]), -np.inf, level[near])))
        height = level[main]
        if not height > 0.0:
            return False
        runs = LineDetector._runs_above(level, main, 0.5 * height)
        main_width = runs[1] - runs[0]
        last = len(t) - 1
        for i in np.flatnonzero((level >= _TWIN_CONTRAST * height) & (np.abs(t) >= _TWIN_GAP * w)):
            if not level[i] >= max(level[max(i - 1, 0)], level[min(i + 1, last)]):
                continue   # not a local maximum
            a, b = LineDetector._runs_above(level, i, 0.5 * level[i])
            if a <= runs[1] and b >= runs[0]:
                continue   # the line's own peak
            if 1.0 / _TWIN_WIDTH <= (b - a) / main_width <= _TWIN_WIDTH:
                return True
        return LineDetector._crosses_a_grid(plan, detect, centre, direction, lo, hi, intr,
                                            float(height), main_width * step)

    @staticmethod
    def _crosses_a_grid(plan: _Plan, detect: np.ndarray, centre: np.ndarray,
                        direction: np.ndarray, lo: float, hi: float, intr: CameraIntrinsics,
                        height: float, width: float) -> bool:
        """
        Whether _GRID_CROSSINGS lines of about the line's width and contrast cross it: a grid.

        Tile grout seen from close by shows one line of a family, its parallels out of view, but
        the crossing family in view. The flattened contrast along rails parallel to the line,
        _GRID_RAIL and 2 _GRID_RAIL widths out on either side (w / 4 apart, over the line's
        extent), in runs above half the line's height that reach _TWIN_CONTRAST of it: a run
        on each inner rail (each used once), at most _GRID_SHIFT widths apart along the line,
        is a line crossing it if both outer rails have a run where that straight line meets
        them (a blob, an occluder's edge or a specular spot does not go on); its width across
        itself (from the runs' length and its angle) within _TWIN_WIDTH of the line's, give or
        take a sample. A tape crossed by one other tape is no grid.
        """
        w = plan.width_px
        step = w / 4.0
        s = np.arange(lo, hi + step, step)
        normal = np.array([-direction[1], direction[0]])
        offsets = np.array([-1.0, 1.0, -2.0, 2.0]) * _GRID_RAIL * w
        px = centre[0] + s * direction[0] + offsets[:, None] * normal[0]
        py = centre[1] + s * direction[1] + offsets[:, None] * normal[1]
        prof, inside = LineDetector._sample(plan, detect, px, py, intr)
        prof[~inside] = 0.0
        # the runs above half the line's height, all rails at once: (rail, start, end) samples
        n = prof.shape[1]
        edges = np.diff(np.pad(prof >= 0.5 * height, ((0, 0), (1, 1))).view(np.int8), axis=1)
        rail, start = np.nonzero(edges == 1)
        end = np.nonzero(edges == -1)[1]     # row-major: in the same order as the starts
        if len(start) == 0:
            return False
        peak = np.maximum.reduceat(prof.ravel(), rail * n + start)
        keep = peak >= _TWIN_CONTRAST * height
        rail, start, end = rail[keep], start[keep] * step, end[keep] * step
        runs = [list(zip(start[rail == k], end[rail == k])) for k in range(4)]
        if min(len(runs[0]), len(runs[1])) < _GRID_CROSSINGS:
            return False

        def met(rail: int, at: float) -> bool:
            return any(a - step <= at <= b for a, b in runs[rail])

        pairs = sorted((abs(0.5 * (c + d) - 0.5 * (a + b)), i, j)
                       for i, (a, b) in enumerate(runs[0]) for j, (c, d) in enumerate(runs[1]))
        used: set = set()
        crossings: list[float] = []
        for shift, i, j in pairs:
            if shift > _GRID_SHIFT * w or ("l", i) in used or ("r", j) in used:
                continue
            (a, b), (c, d) = runs[0][i], runs[1][j]
            at, at2 = 0.5 * (a + b), 0.5 * (c + d)
            mid, slope = 0.5 * (at + at2), at2 - at     # slope: from one inner rail to the other
            if not (met(2, mid - slope) and met(3, mid + slope)):
                continue
            sin = 1.0 / math.hypot(1.0, slope / (2.0 * _GRID_RAIL * w))
            across = 0.5 * ((b - a) + (d - c)) * sin
            # (both widths are measured in samples w / 4 apart: one sample of slack)
            if not width / _TWIN_WIDTH - step <= across <= width * _TWIN_WIDTH + step:
                continue
            used.update((("l", i), ("r", j)))
            if all(abs(mid - m) >= _TWIN_GAP * w for m in crossings):
                crossings.append(mid)
        return len(crossings) >= _GRID_CROSSINGS

    @staticmethod
    def _sample(plan: _Plan, img: np.ndarray, px: np.ndarray, py: np.ndarray,
                intr: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
        """
        Return ``img`` (at the processing resolution) at undistorted full-resolution points.

        (values, whether each point is in the image); points outside get the border's values.
        """
        if intr.has_distortion:
            d = LineDetector._to_distorted(np.column_stack((px.ravel(), py.ravel())), intr)
            px, py = d[:, 0].reshape(px.shape), d[:, 1].reshape(py.shape)
        mx = ((px - plan.roi[0]) / plan.scale).astype(np.float32)
        my = ((py - plan.roi[1]) / plan.scale).astype(np.float32)
        h, wd = img.shape[:2]
        inside = (mx >= 0) & (mx <= wd - 1) & (my >= 0) & (my <= h - 1)
        return cv2.remap(img, mx, my, cv2.INTER_LINEAR).astype(np.float32), inside

    @staticmethod
    def _runs_above(level: np.ndarray, i: int, floor: float) -> tuple[int, int]:
        """Return the run of samples around ``i`` whose level is >= ``floor``: [start, end)."""
        a = i
        while a > 0 and level[a - 1] >= floor:
            a -= 1
        b = i + 1
        while b < len(level) and level[b] >= floor:
            b += 1
        return a, b

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _to_undistorted(nz: np.ndarray, flat: np.ndarray, plan: _Plan) -> np.ndarray:
        """
        Processing-resolution pixels -> undistorted full-resolution pixel coordinates.

        ``nz``: their (x, y) indices (N x 2), ``flat``: their flat indices in the image.
        cv2.pyrDown centres output pixel i on input pixel 2i, hence u = i * scale exactly.
        """
        if plan.lut is None:
            pts = nz.astype(np.float64)   # integers: the float arithmetic below is exact
            pts *= plan.scale
            return _minus(pts, (-plan.roi[0], -plan.roi[1]))   # + the ROI's corner
        return plan.lut.reshape(-1, 2).take(flat, axis=0).astype(np.float64)

    @staticmethod
    def _to_distorted(ideal_px: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
        if not intr.has_distortion:
            return ideal_px
        n = np.column_stack(((ideal_px[:, 0] - intr.cx) / intr.fx,
                             (ideal_px[:, 1] - intr.cy) / intr.fy))
        return intr.normalized_to_pixels(n)

    @staticmethod
    def _features(centre: np.ndarray, direction: np.ndarray,
                  ideal: CameraIntrinsics) -> tuple[float, float]:
        p = ideal.pixels_to_image_plane(np.array([centre, centre + 100.0 * direction]))
        return features_from_points(p[0], p[1])

    def _fit_candidates(self, pts: np.ndarray, half_band: float, scale: int,
                        min_points: int) -> list[_Candidate]:
        """
        Lines in one connected component.

        One for a clean strip; for crossing tapes (or a blob on the tape) sequential RANSAC
        gives the best line and then the best of the rest.
        """
        found: list[_Candidate] = []
        while len(pts) >= max(3, min_points) and len(found) < 2:
            centre, direction, _, rel = _weighted_axis(pts)   # rel = pts - centre
            normal = np.array([-direction[1], direction[0]])
            inl = np.abs(rel @ normal) <= half_band
            count = np.count_nonzero(inl)
            if count / len(inl) < 0.9 and len(pts) >= 10:   # = inl.mean()
                best = self._ransac(pts, half_band)
                if best is not None:
                    nrm = np.array([-best[1][1], best[1][0]])
                    inl = np.abs(_minus(pts, best[0]) @ nrm) <= half_band
                    if np.count_nonzero(inl) >= 3:
                        centre, direction, _, _ = _weighted_axis(pts.compress(inl, axis=0))
                        normal = np.array([-direction[1], direction[0]])
                        rel = _minus(pts, centre)
                        inl = np.abs(rel @ normal) <= half_band
                    count = np.count_nonzero(inl)
            if count < 3:
                break
            support, _, _ = _support_and_extent(rel.compress(inl, axis=0) @ direction,
                                                bin_px=float(scale))
            found.append(_Candidate(centre, direction, support))
            pts = pts.compress(~inl, axis=0)
        return found

    def _ransac(self, pts: np.ndarray, half_band: float) -> tuple[np.ndarray, np.ndarray] | None:
        """
        Return (point, unit direction) of the best 2-point hypothesis.

        The best has the most points within half_band.
        """
        # fixed draws: the same image gives the same line, whatever the frames before it
        sample = pts if len(pts) <= len(_RANSAC_SAMPLE) else pts.take(
            (_RANSAC_SAMPLE * len(pts)).astype(np.intp), axis=0)
        n = len(sample)
        a = sample.take((_RANSAC_PAIRS[0] * n).astype(np.intp), axis=0)
        t = sample.take((_RANSAC_PAIRS[1] * n).astype(np.intp), axis=0) - a
        norm = np.hypot(t[:, 0], t[:, 1])
        ok = norm >= 4.0 * half_band
        if not ok.any():
            return None
        a, t, norm = a.compress(ok, axis=0), t.compress(ok, axis=0), norm.compress(ok)
        tx, ty = t[:, 0] / norm, t[:, 1] / norm
        # |n . (p - a)| for every sample point x hypothesis, n = (-t_y, t_x); in place (the
        # same operations as with temporaries), in blocks of points (temporaries over ~256 kB
        # cost twice as much here)
        nx = -ty
        offset = nx * a[:, 0] + tx * a[:, 1]
        sx, sy = sample[:, 0].copy(), sample[:, 1].copy()
        counts = np.zeros(len(nx), np.intp)
        for i in range(0, n, _RANSAC_BLOCK):
            dist = np.multiply.outer(sx[i:i + _RANSAC_BLOCK], nx)
            dist += np.multiply.outer(sy[i:i + _RANSAC_BLOCK], tx)
            dist -= offset
            np.abs(dist, out=dist)
            # (a block's counts fit 16 bits, which numpy sums 2x faster than count_nonzero)
            counts += (dist <= half_band).view(np.uint8).sum(axis=0, dtype=np.uint16)
        k = int(np.argmax(counts))
        return a[k], np.array([tx[k], ty[k]])

    def _continuity_distance(self, rho: float, theta: float) -> float:
        """Normalised distance of a candidate (either direction) to the previous line."""
        best = math.inf
        for r, t in ((rho, theta), (-rho, theta + math.pi)):
            dt = abs(wrap_angle(t - self._prev_theta)) / self._config.max_jump_theta
            dr = abs(r - self._prev_rho) / self._config.max_jump_rho
            best = min(best, max(dt, dr))
        return best

    def _choose(self, candidates: Sequence[_Candidate]) -> _Candidate:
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


def draw_detection(image: np.ndarray, result: LineMeasurement,
                   roi: tuple[int, int, int, int] | None = None,
                   channel_order: str = "bgr") -> np.ndarray:
    """
    Return a BGR copy of the frame with the detected line drawn on it.

    The frame is grey, or colour in ``channel_order``; the direction of travel is drawn too.
    """
    if image.ndim == 2:
        img = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    else:
        img = cv2.cvtColor(image, cv2.COLOR_RGB2BGR) if channel_order == "rgb" else image.copy()
    if roi is not None:
        cv2.rectangle(img, (roi[0], roi[1]), (roi[2] - 1, roi[3] - 1), (255, 128, 0), 1)
    if result.found and result.endpoints_px is not None:
        (u0, v0), (u1, v1) = result.endpoints_px
        cv2.arrowedLine(img, (int(round(u0)), int(round(v0))), (int(round(u1)), int(round(v1))),
                        (0, 0, 255), 2, cv2.LINE_AA, tipLength=0.05)
        text = (f"rho {result.rho:+.3f} theta {math.degrees(result.theta):+.1f} deg "
                f"conf {result.confidence:.2f}")
    else:
        text = f"no line: {result.reason}"
    cv2.putText(img, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 255, 255), 1, cv2.LINE_AA)
    return img
