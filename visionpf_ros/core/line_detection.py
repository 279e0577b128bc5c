"""Line (tape) detection in a downward camera image -> image-plane features (rho, theta).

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
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from .camera import CameraIntrinsics, features_from_points, wrap_angle

POLARITIES = ("dark", "light")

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
CHANNELS = ("gray", "red", "green", "blue")


class ImageFormatError(ValueError):
    """The image buffer cannot be interpreted; ``kind`` names the problem (size, encoding, step, length)."""

    def __init__(self, message: str, kind: str) -> None:
        super().__init__(message)
        self.kind = kind


def image_to_gray(data, width: int, height: int, step: int, encoding: str,
                  is_bigendian: bool = False, channel: str = "gray") -> np.ndarray:
    """8-bit grey H x W view/copy of a sensor_msgs/Image-like buffer, honouring ``step``.

    ``channel`` (colour encodings only): "gray" = luma, or one of "red", "green", "blue" (a
    coloured tape whose luma is close to the floor's stands out in one channel).
    Raises ImageFormatError with the reason when the buffer does not describe an image.
    """
    if channel not in CHANNELS:
        raise ValueError(f"channel must be one of {CHANNELS}, got {channel!r}")
    if width <= 0 or height <= 0:
        raise ImageFormatError(f"zero-sized image ({width}x{height})", "size")
    if encoding not in _ENCODINGS:
        raise ImageFormatError(f"unsupported encoding '{encoding}' (supported: {', '.join(SUPPORTED_ENCODINGS)})",
                               "encoding")
    bpp, channels = _ENCODINGS[encoding]
    if step < width * bpp:
        raise ImageFormatError(f"step {step} < width {width} x {bpp} bytes per pixel for {encoding}", "step")
    buf = np.frombuffer(data, dtype=np.uint8)
    if buf.size != height * step:
        raise ImageFormatError(f"data length {buf.size} != height {height} x step {step} = {height * step}",
                               "length")
    if bpp == 2:
        if step % 2:
            raise ImageFormatError(f"odd step {step} for 16-bit encoding {encoding}", "step")
        rows = np.frombuffer(data, dtype=">u2" if is_bigendian else "<u2").reshape(height, step // 2)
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
    if channel != "gray":
        order = "rgb" if encoding.startswith("rgb") else "bgr"
        return cv2.extractChannel(img, order.index(channel[0]))
    code = {"bgr8": cv2.COLOR_BGR2GRAY, "8UC3": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY}[encoding]
    return cv2.cvtColor(img, code)


@dataclass(frozen=True)
class DetectorConfig:
    """Detector parameters (pixel sizes refer to the full-resolution image)."""

    polarity: str = "dark"             # "dark": tape darker than the floor; "light": brighter
    tape_width_px: float = 8.0         # expected tape width [px] (0.05 m at 1 m, f = 160 px)
    roi: tuple[int, int, int, int] = (0, 0, 0, 0)  # x, y, width, height [px]; width/height 0 = to the edge
    downsample: int = 1                # pyramid levels processed below full resolution (0..3)
    smoothing_sigma: float = 1.0       # Gaussian sigma [px at the processing resolution]; 0 = off
    background_kernel_factor: float = 3.0  # flattening square = this x tape width
    normalize_illumination: bool = True    # divide the flattened contrast by the local floor level
    line_filter: bool = False          # oriented line filters before thresholding (heavy floor texture; +0.5 ms)
    threshold: float = 0.0             # > 0: fixed threshold on the flattened contrast [0..255]; 0 = automatic
    noise_factor: float = 4.0          # automatic threshold >= background median + this x noise sigma
    min_contrast: float = 8.0          # automatic threshold never below this [levels]
    min_length_px: float = 40.0        # shortest accepted tape support [px]
    min_confidence: float = 0.3        # below: no line
    forward_direction: float = 0.0     # [rad] first-frame direction of travel, within +-90 deg
    continuity_timeout: float = 1.0    # [s] after this long without a line the direction is re-initialised
    max_jump_theta: float = 0.5        # [rad] a candidate within this (and max_jump_rho) of the previous line is "continuous"
    max_jump_rho: float = 0.3          # [image-plane units]
    unwrap_theta: bool = False         # True: theta continuous (may leave [-pi, pi)); False: wrapped
    max_candidates: int = 8            # components examined per frame (largest first)

    def __post_init__(self) -> None:
        def check(ok: bool, msg: str) -> None:
            if not ok:
                raise ValueError(msg)

        check(self.polarity in POLARITIES, f"polarity must be one of {POLARITIES}, got {self.polarity!r}")
        for name in ("tape_width_px", "smoothing_sigma", "background_kernel_factor", "threshold",
                     "noise_factor", "min_contrast", "min_length_px", "min_confidence",
                     "forward_direction", "continuity_timeout", "max_jump_theta", "max_jump_rho"):
            value = getattr(self, name)
            check(isinstance(value, (int, float)) and math.isfinite(value), f"{name} must be finite, got {value!r}")
        check(1.0 <= self.tape_width_px <= 200.0, f"tape_width_px must be in [1, 200], got {self.tape_width_px}")
        check(0 <= self.downsample <= 3, f"downsample must be in [0, 3], got {self.downsample}")
        check(0.0 <= self.smoothing_sigma <= 10.0, f"smoothing_sigma must be in [0, 10], got {self.smoothing_sigma}")
        check(1.5 <= self.background_kernel_factor <= 20.0,
              f"background_kernel_factor must be in [1.5, 20], got {self.background_kernel_factor}")
        check(0.0 <= self.threshold <= 255.0, f"threshold must be in [0, 255], got {self.threshold}")
        check(0.0 <= self.noise_factor <= 20.0, f"noise_factor must be in [0, 20], got {self.noise_factor}")
        check(0.0 <= self.min_contrast <= 255.0, f"min_contrast must be in [0, 255], got {self.min_contrast}")
        check(2.0 <= self.min_length_px <= 10000.0, f"min_length_px must be in [2, 10000], got {self.min_length_px}")
        check(0.0 <= self.min_confidence <= 1.0, f"min_confidence must be in [0, 1], got {self.min_confidence}")
        check(self.continuity_timeout >= 0.0, f"continuity_timeout must be >= 0, got {self.continuity_timeout}")
        check(0.0 < self.max_jump_theta <= math.pi, f"max_jump_theta must be in (0, pi], got {self.max_jump_theta}")
        check(self.max_jump_rho > 0.0, f"max_jump_rho must be > 0, got {self.max_jump_rho}")
        check(1 <= self.max_candidates <= 64, f"max_candidates must be in [1, 64], got {self.max_candidates}")
        check(len(self.roi) == 4 and all(int(v) == v and v >= 0 for v in self.roi),
              f"roi must be 4 non-negative integers (x, y, width, height), got {self.roi!r}")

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
    endpoints_px: tuple[tuple[float, float], tuple[float, float]] | None = None  # along travel, distorted pixels
    support_px: float = 0.0            # tape length covered by pixels [px]
    coverage: float = 0.0              # support / visible chord
    contrast_to_noise: float = 0.0
    residual_px: float = 0.0           # weighted rms distance of the inliers to the line [px]
    inliers: int = 0
    threshold: float = 0.0             # used on the flattened contrast [levels]
    candidates: int = 0

    @staticmethod
    def none(reason: str, **diag) -> "LineMeasurement":
        return LineMeasurement(False, reason=reason, **diag)


@dataclass
class _Candidate:
    centre: np.ndarray                 # point on the line, undistorted full-res px
    direction: np.ndarray              # unit vector (sign arbitrary)
    support: float                     # px
    rho: float = 0.0                   # features for `direction`
    theta: float = 0.0


def _weighted_axis(pts: np.ndarray, w: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Weighted total least squares line: centroid, unit direction, rms perpendicular distance
    (principal axis of the 2x2 scatter matrix, in closed form)."""
    if w is None:
        c = pts.mean(axis=0)
        d = pts - c
        sxx, syy, sxy = (d[:, 0] @ d[:, 0]) / len(pts), (d[:, 1] @ d[:, 1]) / len(pts), (d[:, 0] @ d[:, 1]) / len(pts)
    else:
        sw = w.sum()
        c = (w @ pts) / sw
        d = pts - c
        wd0, wd1 = w * d[:, 0], w * d[:, 1]
        sxx, syy, sxy = (wd0 @ d[:, 0]) / sw, (wd1 @ d[:, 1]) / sw, (wd0 @ d[:, 1]) / sw
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    half_trace, root = 0.5 * (sxx + syy), math.hypot(0.5 * (sxx - syy), sxy)
    return c, np.array([math.cos(angle), math.sin(angle)]), math.sqrt(max(half_trace - root, 0.0))


def _support_and_extent(proj: np.ndarray, bin_px: float) -> tuple[float, float, float]:
    """Length covered by points (occupied bins x bin size) and the extreme projections."""
    lo, hi = float(proj.min()), float(proj.max())
    occupied = np.count_nonzero(np.bincount(((proj - lo) * (1.0 / bin_px)).astype(np.int64)))
    return occupied * bin_px, lo, hi


def _chord_length(centre: np.ndarray, direction: np.ndarray, box: tuple[float, float, float, float]) -> float:
    """Length of the infinite line (centre, direction) inside the box (x0, y0, x1, y1), Liang-Barsky."""
    t0, t1 = -1e9, 1e9
    for p, dp, lo, hi in ((centre[0], direction[0], box[0], box[2]), (centre[1], direction[1], box[1], box[3])):
        if abs(dp) < 1e-12:
            if p < lo or p > hi:
                return 0.0
            continue
        a, b = (lo - p) / dp, (hi - p) / dp
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return max(0.0, t1 - t0)


class LineDetector:
    """Detects the dominant tape line and tracks its direction of travel frame to frame."""

    def __init__(self, config: DetectorConfig = DetectorConfig()) -> None:
        self._config = config
        self._rng = np.random.default_rng(0)  # RANSAC sampling, deterministic
        self._lut_key: tuple | None = None
        self._lut: np.ndarray | None = None   # H x W x 2 undistorted pixel coordinates (distorted cameras)
        self._line_kernels: list[np.ndarray] | None = None
        self.reset()

    @property
    def config(self) -> DetectorConfig:
        return self._config

    @config.setter
    def config(self, config: DetectorConfig) -> None:
        """New parameters take effect on the next frame; the tracking state is kept."""
        self._config = config

    def reset(self) -> None:
        """Forget the previous line (next frame uses forward_direction)."""
        self._prev_theta: float | None = None   # unwrapped [rad]
        self._prev_rho: float | None = None
        self._prev_stamp: float | None = None    # of the last frame with a line [s]
        self._last_stamp: float | None = None

    # ------------------------------------------------------------------ public
    def process(self, gray: np.ndarray, intrinsics: CameraIntrinsics, stamp: float | None = None) -> LineMeasurement:
        """Detect the line in an 8-bit grey image of the camera described by ``intrinsics``.

        ``stamp`` [s] (the image time) drives the continuity timeout; a stamp earlier than the
        previous one (bag loop, simulator reset) resets the tracking.
        """
        if gray.ndim != 2 or gray.dtype != np.uint8:
            raise ValueError(f"expected an 8-bit single-channel image, got {gray.dtype} {gray.shape}")
        if gray.shape != (intrinsics.height, intrinsics.width):
            raise ValueError(f"image {gray.shape[1]}x{gray.shape[0]} does not match the camera "
                             f"{intrinsics.width}x{intrinsics.height}")
        self._update_continuity(stamp)
        result = self._detect(gray, intrinsics)
        if result.found and stamp is not None:
            self._prev_stamp = stamp
        return result

    # ------------------------------------------------------------------ stages
    def _update_continuity(self, stamp: float | None) -> None:
        if stamp is None:
            return
        if self._last_stamp is not None and stamp < self._last_stamp:
            self.reset()
        elif self._prev_stamp is not None and stamp - self._prev_stamp > self._config.continuity_timeout:
            self._prev_theta = self._prev_rho = None
        self._last_stamp = stamp

    def _flatten(self, gray_roi: np.ndarray) -> tuple[np.ndarray, int]:
        """Flattened contrast image (uint8, tape bright) at the processing resolution, and its scale."""
        cfg = self._config
        img = gray_roi
        for _ in range(cfg.downsample):
            img = cv2.pyrDown(img)
        scale = 2 ** cfg.downsample
        if cfg.smoothing_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), cfg.smoothing_sigma)
        k = int(round(cfg.background_kernel_factor * cfg.tape_width_px / scale)) | 1
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (max(k, 3), max(k, 3)))
        if cfg.polarity == "dark":
            floor = cv2.morphologyEx(img, cv2.MORPH_CLOSE, kernel)
            resp = cv2.subtract(floor, img)
        else:
            floor = cv2.morphologyEx(img, cv2.MORPH_OPEN, kernel)
            resp = cv2.subtract(img, floor)
        if cfg.normalize_illumination:
            # contrast relative to the local level, rescaled so a mid-grey floor keeps its levels
            resp = cv2.divide(resp, cv2.max(floor, 16), scale=128.0)
        return resp, scale

    def _line_filtered(self, resp: np.ndarray) -> np.ndarray:
        """Max over 8 orientations of a 9 px line average: the tape (long) keeps its contrast,
        floor texture blotches (short) are averaged down."""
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
        total = hist.sum()
        levels = np.arange(256, dtype=np.float64)
        cdf = np.cumsum(hist)
        median = float(np.searchsorted(cdf, 0.5 * total))
        lo = np.searchsorted(cdf, 0.25 * total)
        hi = np.searchsorted(cdf, 0.75 * total)
        sigma = max(float(hi - lo) / 1.349, 0.5)    # IQR of a normal distribution
        w0 = cdf
        m0 = np.cumsum(hist * levels)
        w1 = total - w0
        with np.errstate(divide="ignore", invalid="ignore"):
            between = (m0[-1] * w0 - m0 * total) ** 2 / (w0 * w1)
        between[~np.isfinite(between)] = 0.0
        otsu = float(np.argmax(between))
        return otsu, median, sigma

    def _detect(self, gray: np.ndarray, intr: CameraIntrinsics) -> LineMeasurement:
        cfg = self._config
        x0, y0, x1, y1 = cfg.roi_in(intr.width, intr.height)
        if x1 - x0 < 8 or y1 - y0 < 8:
            return LineMeasurement.none(f"region of interest {cfg.roi} leaves {max(x1 - x0, 0)}x{max(y1 - y0, 0)} px")
        resp, scale = self._flatten(gray[y0:y1, x0:x1])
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
        diag = dict(threshold=thr)
        if nz is None:
            return LineMeasurement.none("no pixel above the threshold", **diag)
        nz = nz.reshape(-1, 2)
        xs, ys = nz[:, 0], nz[:, 1]
        # Labels only (the stats variant costs 4x more); areas come from the mask pixels.
        _, labels = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
        point_labels = labels[ys, xs]
        # > 0 on the mask (without the line filter); the floor keeps line-filtered pixels in
        weights = np.maximum(resp[ys, xs].astype(np.float64) - 0.5 * thr, 1.0)
        pts = self._to_undistorted(xs, ys, scale, x0, y0, intr)

        sizes = np.bincount(point_labels)
        min_area = cfg.min_length_px / scale  # a 1 px wide strip of the minimum length
        big = np.flatnonzero(sizes >= min_area)
        big = big[big > 0]  # label 0 is the background
        order = big[np.argsort(-sizes[big], kind="stable")][:cfg.max_candidates]
        half_band = 0.5 * cfg.tape_width_px + 1.0 * scale
        ideal = CameraIntrinsics(intr.width, intr.height, intr.fx, intr.fy, intr.cx, intr.cy)
        candidates = []
        for lab in order:
            for cand in self._fit_candidates(pts[point_labels == lab], half_band, scale, int(min_area)):
                if cand.support >= cfg.min_length_px:
                    cand.rho, cand.theta = self._features(cand.centre, cand.direction, ideal)
                    candidates.append(cand)
        diag["candidates"] = len(candidates)
        if not candidates:
            return LineMeasurement.none("no elongated component", **diag)
        chosen = self._choose(candidates)

        # Refinement on all mask pixels near the chosen line (collinear pieces included).
        centre, direction = chosen.centre, chosen.direction
        band = 1.5 * half_band
        for _ in range(3):
            normal = np.array([-direction[1], direction[0]])
            dist = (pts - centre) @ normal
            sel = np.abs(dist) <= band
            if sel.sum() < 3:
                return LineMeasurement.none("refinement lost the line", **diag)
            new_centre, new_dir, rms = _weighted_axis(pts[sel], weights[sel])
            if new_dir @ direction < 0:
                new_dir = -new_dir
            centre, direction = new_centre, new_dir
        inl = pts[sel]
        proj = (inl - centre) @ direction
        support, lo, hi = _support_and_extent(proj, bin_px=float(scale))
        box = (x0 - 0.5, y0 - 0.5, x1 - 0.5, y1 - 0.5)
        chord = max(_chord_length(centre, direction, box), support)
        coverage = min(1.0, support / max(chord, 1e-9))
        contrast = float(np.median(detect[ys[sel], xs[sel]]) - median)
        cnr = contrast / noise
        cnr_term = float(np.clip((cnr - 2.0) / 4.0, 0.0, 1.0))
        confidence = float(np.clip(coverage * cnr_term, 0.0, 1.0))

        rho, theta = self._features(centre, direction, ideal)
        rho, theta, sign = self._resolve(rho, theta)
        travel = sign * direction
        along = sign * proj
        p_start, p_end = centre + travel * along.min(), centre + travel * along.max()
        endpoints = self._to_distorted(np.array([p_start, p_end]), intr)
        diag.update(support_px=support, coverage=coverage, contrast_to_noise=cnr, residual_px=rms,
                    inliers=int(sel.sum()), endpoints_px=(tuple(endpoints[0]), tuple(endpoints[1])))
        if support < cfg.min_length_px:
            return LineMeasurement.none(f"tape support {support:.0f} px < min_length_px", **diag)
        if confidence < cfg.min_confidence:
            return LineMeasurement.none(f"confidence {confidence:.2f} < min_confidence", **diag)
        self._commit(rho, theta)
        out_theta = theta if cfg.unwrap_theta else wrap_angle(theta)
        return LineMeasurement(True, rho, out_theta, confidence, **diag)

    # ------------------------------------------------------------------ helpers
    def _to_undistorted(self, xs: np.ndarray, ys: np.ndarray, scale: int, x0: int, y0: int,
                        intr: CameraIntrinsics) -> np.ndarray:
        """Processing-resolution pixel indices -> undistorted full-resolution pixel coordinates.

        cv2.pyrDown centres output pixel i on input pixel 2i, hence u = i * scale exactly.
        """
        u = xs * scale + x0
        v = ys * scale + y0
        if not intr.has_distortion:
            return np.column_stack((u, v)).astype(np.float64)
        lut = self._undistortion_lut(intr)
        return lut[v, u].astype(np.float64)

    def _undistortion_lut(self, intr: CameraIntrinsics) -> np.ndarray:
        key = (intr.width, intr.height, intr.fx, intr.fy, intr.cx, intr.cy, intr.distortion)
        if key != self._lut_key:
            u, v = np.meshgrid(np.arange(intr.width, dtype=np.float64), np.arange(intr.height, dtype=np.float64))
            n = intr.pixels_to_normalized(np.column_stack((u.ravel(), v.ravel())))
            ideal = np.column_stack((intr.fx * n[:, 0] + intr.cx, intr.fy * n[:, 1] + intr.cy))
            self._lut = ideal.reshape(intr.height, intr.width, 2).astype(np.float32)
            self._lut_key = key
        return self._lut

    @staticmethod
    def _to_distorted(ideal_px: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
        if not intr.has_distortion:
            return ideal_px
        n = np.column_stack(((ideal_px[:, 0] - intr.cx) / intr.fx, (ideal_px[:, 1] - intr.cy) / intr.fy))
        return intr.normalized_to_pixels(n)

    @staticmethod
    def _features(centre: np.ndarray, direction: np.ndarray, ideal: CameraIntrinsics) -> tuple[float, float]:
        p = ideal.pixels_to_image_plane(np.array([centre, centre + 100.0 * direction]))
        return features_from_points(p[0], p[1])

    def _fit_candidates(self, pts: np.ndarray, half_band: float, scale: int, min_points: int) -> list[_Candidate]:
        """Lines in one connected component: one for a clean strip; for crossing tapes (or a
        blob on the tape) sequential RANSAC gives the best line and then the best of the rest."""
        found: list[_Candidate] = []
        while len(pts) >= max(3, min_points) and len(found) < 2:
            centre, direction, _ = _weighted_axis(pts)
            normal = np.array([-direction[1], direction[0]])
            inl = np.abs((pts - centre) @ normal) <= half_band
            if inl.mean() < 0.9 and len(pts) >= 10:
                best = self._ransac(pts, half_band)
                if best is not None:
                    nrm = np.array([-best[1][1], best[1][0]])
                    inl = np.abs((pts - best[0]) @ nrm) <= half_band
                    if inl.sum() >= 3:
                        centre, direction, _ = _weighted_axis(pts[inl])
                        inl = np.abs((pts - centre) @ np.array([-direction[1], direction[0]])) <= half_band
            if inl.sum() < 3:
                break
            support, _, _ = _support_and_extent((pts[inl] - centre) @ direction, bin_px=float(scale))
            found.append(_Candidate(centre, direction, support))
            pts = pts[~inl]
        return found

    def _ransac(self, pts: np.ndarray, half_band: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(point, unit direction) of the 2-point hypothesis with the most points within half_band."""
        sample = pts if len(pts) <= 400 else pts[self._rng.choice(len(pts), 400, replace=False)]
        a = sample[self._rng.integers(0, len(sample), 128)]
        t = sample[self._rng.integers(0, len(sample), 128)] - a
        norm = np.hypot(t[:, 0], t[:, 1])
        ok = norm >= 4.0 * half_band
        if not ok.any():
            return None
        a, t = a[ok], t[ok] / norm[ok, None]
        # |n . (p - a)| for every hypothesis x sample point, n = (-t_y, t_x)
        dist = np.abs(np.outer(-t[:, 1], sample[:, 0]) + np.outer(t[:, 0], sample[:, 1])
                      - (-t[:, 1] * a[:, 0] + t[:, 0] * a[:, 1])[:, None])
        k = int(np.argmax((dist <= half_band).sum(axis=1)))
        return a[k], t[k]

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
        dists = [self._continuity_distance(c.rho, c.theta) for c in candidates]
        k = int(np.argmin(dists))
        return candidates[k] if dists[k] <= 1.0 else dominant

    def _resolve(self, rho: float, theta: float) -> tuple[float, float, int]:
        """Pick the direction of travel: (rho, theta [unwrapped], +1 if the fitted direction was kept)."""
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


def draw_detection(gray_or_bgr: np.ndarray, result: LineMeasurement, roi: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """BGR copy of the frame with the detected line (and its direction of travel) drawn on it."""
    img = cv2.cvtColor(gray_or_bgr, cv2.COLOR_GRAY2BGR) if gray_or_bgr.ndim == 2 else gray_or_bgr.copy()
    if roi is not None:
        cv2.rectangle(img, (roi[0], roi[1]), (roi[2] - 1, roi[3] - 1), (255, 128, 0), 1)
    if result.found and result.endpoints_px is not None:
        (u0, v0), (u1, v1) = result.endpoints_px
        cv2.arrowedLine(img, (int(round(u0)), int(round(v0))), (int(round(u1)), int(round(v1))),
                        (0, 0, 255), 2, cv2.LINE_AA, tipLength=0.05)
        text = f"rho {result.rho:+.3f} theta {math.degrees(result.theta):+.1f} deg conf {result.confidence:.2f}"
    else:
        text = f"no line: {result.reason}"
    cv2.putText(img, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 255, 255), 1, cv2.LINE_AA)
    return img
