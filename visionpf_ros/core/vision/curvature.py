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
Curved tape in a downward camera image -> (rho, theta, kappa) at its nearest point.

(rho, theta) are the features of the tape's tangent at the point nearest the optical axis,
kappa the image-plane curvature there.

ROS-free, independent of ``line_detection`` (which fits one straight line). Pipeline:

1. grey image, Gaussian smoothing, morphological black-hat (dark tape) or top-hat (light
   tape) with a square a few tape widths wide: floor shading vanishes, thin structures of
   the tape's polarity remain;
2. threshold = max(background median + k * noise sigma (MAD), halfway to the brightest
   0.5 %, min_contrast); the connected components of the mask that are elongated (longer
   than 4 tape widths) and large; the tape is the largest one, or a comparable one (at least
   30 % of it: a hairpin's second branch) nearer the image-plane origin (the optical axis);
3. every pixel of that component, weighted by its flattened contrast, is mapped to {Im}
   (undistorted, unit focal length: ``CameraIntrinsics.pixels_to_image_plane``);
4. a circle through the pixels within ``window`` of the current nearest point, fitted by
   weighted geometric least squares in the tangent form (rho, theta, kappa) of
   docs/curved_paths.md: a point p has u = t . p, w = n . p - rho and the exact signed
   distance d = 2 f / (1 + sqrt(1 - 2 kappa f)), f = w - kappa (u^2 + w^2) / 2, stable for
   kappa -> 0 (a straight tape is kappa = 0, not an infinite radius). Start: an algebraic
   (Kasa) circle fit; then Gauss-Newton, re-selecting the window around the new nearest
   point. Sub-pixel: the symmetric cross-section makes the weighted centre line unbiased;
5. direction of travel by continuity with the previous frame's theta (first frame: within
   +-90 deg of the forward axis), which also fixes the sign of kappa (positive: turning left);
6. confidence in [0, 1] from the support along the window and the residual spread;
   covariance of (rho, theta, kappa) from the Gauss-Newton normal matrix, scaled by the
   residual variance and by the number of pixels across the tape (neighbouring pixels of one
   cross-section are not independent);
7. the path's end: when the fitted nearest point lies farther than ``end_margin`` from every
   tape pixel, the tape stops before the point nearest the camera: "path end", no line.

Robust to the tape leaving the frame on a tight bend (a partial arc is a full-rank fit) and to
the path's end (step 7).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..geometry.camera import CameraIntrinsics, wrap_angle
from ..parameters import ParameterSet, ParamSpec

POLARITIES = ("auto", "dark", "light")


@dataclass(frozen=True)
class CurvatureConfig:
    """Parameters of :class:`CurveEstimator` (pixel sizes at full resolution)."""

    polarity: str = "dark"            # "auto": the stronger of black-hat and top-hat per frame
    tape_width_px: float = 8.0        # expected tape width [px]; 0: tape_width_m seen from
    tape_width_m: float = 0.05        # camera_height with the focal length of the frame
    camera_height: float = 1.0        # [m]
    smoothing_sigma: float = 1.0      # [px]; 0 = off
    threshold_k: float = 3.0          # threshold >= median + k * MAD sigma of the response
    min_contrast: float = 12.0        # grey levels
    min_pixels: int = 60              # smallest tape component [px]
    window: float = 0.8               # radius of the fit window around the nearest point [Im]
    end_margin: float = 0.06          # [Im]: nearest point this far from the tape = path end
    iterations: int = 6               # Gauss-Newton steps per window
    forward_direction: float = 0.0    # [rad] travel direction assumed on the first frame

    def __post_init__(self) -> None:
        if self.polarity not in POLARITIES:
            raise ValueError(f"polarity must be one of {POLARITIES}, got {self.polarity!r}")
        for name in ("window", "end_margin", "threshold_k", "tape_width_m", "camera_height"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if not (math.isfinite(self.tape_width_px) and self.tape_width_px >= 0.0):
            raise ValueError(f"tape_width_px must be >= 0, got {self.tape_width_px}")
        if not self.smoothing_sigma >= 0.0:
            raise ValueError(f"smoothing_sigma must be >= 0, got {self.smoothing_sigma}")
        if self.min_pixels < 3 or self.iterations < 1:
            raise ValueError("min_pixels must be >= 3 and iterations >= 1")


@dataclass(frozen=True)
class CurvatureSettings:
    """The line_detector node's curvature output: on or off, and the estimator's fields."""

    enabled: bool = False
    window: float = 0.8
    end_margin: float = 0.06
    min_pixels: int = 60

    def estimator_config(self, polarity: str = "dark", tape_width_px: float = 8.0,
                         forward_direction: float = 0.0, tape_width_m: float = 0.05,
                         camera_height: float = 1.0) -> CurvatureConfig:
        """Build the estimator's config with the tape's polarity and width of the line detector."""
        return CurvatureConfig(polarity=polarity, tape_width_px=tape_width_px,
                               tape_width_m=tape_width_m, camera_height=camera_height,
                               window=self.window, end_margin=self.end_margin,
                               min_pixels=self.min_pixels, forward_direction=forward_direction)


def _build_settings(v) -> CurvatureSettings:
    settings = CurvatureSettings(v["curvature_enabled"], v["curvature_window"],
                                 v["curvature_end_margin"], v["curvature_min_pixels"])
    settings.estimator_config()  # CurvatureConfig checks the fields
    return settings


# the line_detector node's curvature parameters (with LINE_DETECTOR_PARAMETERS)
CURVATURE_PARAMETERS: ParameterSet[CurvatureSettings] = ParameterSet((
    ParamSpec("curvature_enabled", False, "also publish curve_features: rho, theta and the "
              "image-plane curvature of the tape's tangent at its point nearest the optical "
              "axis (docs/curved_paths.md)"),
    ParamSpec("curvature_window", 0.8, "radius of the curvature fit window around the nearest "
              "point, image-plane units (m at h = 1 m)", "", 0.05, 10.0),
    ParamSpec("curvature_end_margin", 0.06, "the tape counts as ended when the nearest point of "
              "the fitted curve is this far from every tape pixel (image-plane units)", "",
              0.001, 1.0),
    ParamSpec("curvature_min_pixels", 60, "smallest tape component for the curvature fit", "px",
              3, 1000000),
), _build_settings)


@dataclass(frozen=True)
class CurveMeasurement:
    """(rho, theta, kappa) of the tape's tangent at the point nearest the image-plane origin."""

    valid: bool
    rho: float = math.nan
    theta: float = math.nan
    kappa: float = math.nan          # image-plane curvature, positive turning left
    confidence: float = 0.0
    covariance: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))
    reason: str = ""
    support: int = 0                 # pixels in the fit window
    path_end: bool = False           # the tape ends before the nearest point

    @staticmethod
    def none(reason: str, **kw) -> "CurveMeasurement":
        return CurveMeasurement(False, reason=reason, **kw)


def signed_distances(px: np.ndarray, py: np.ndarray, rho: float, theta: float,
                     kappa: float) -> np.ndarray:
    """
    Exact signed distance of points to the circle (rho, theta, kappa) (positive: left).

    The circle is tangent to the line (rho, theta) at its point rho n nearest the origin,
    with curvature kappa; kappa = 0 is that line.
    """
    s, c = math.sin(theta), math.cos(theta)
    u = c * px + s * py
    w = -s * px + c * py - rho
    f = w - 0.5 * kappa * (u * u + w * w)
    return 2.0 * f / (1.0 + np.sqrt(np.maximum(1.0 - 2.0 * kappa * f, 0.0)))


def circle_to_features(cx: float, cy: float, radius: float,
                       theta_hint: float) -> tuple[float, float, float]:
    """(rho, theta, kappa) of a circle, travelled in the direction closest to ``theta_hint``."""
    dist = math.hypot(cx, cy)
    if dist == 0.0:
        raise ValueError("the image-plane origin is the circle's centre")
    ux, uy = -cx / dist, -cy / dist  # from the centre towards the origin
    theta = math.atan2(ux, -uy)  # the tangent (-uy, ux), or its opposite
    if abs(wrap_angle(theta - theta_hint)) > math.pi / 2:
        theta = wrap_angle(theta + math.pi)
    nx, ny = -math.sin(theta), math.cos(theta)
    tpx, tpy = cx + radius * ux, cy + radius * uy  # nearest point
    # positive curvature when the centre lies on the travel's left
    kappa = (1.0 if nx * (cx - tpx) + ny * (cy - tpy) > 0.0 else -1.0) / radius
    return nx * tpx + ny * tpy, theta, kappa


def distance_jacobian(px: np.ndarray, py: np.ndarray, rho: float, theta: float,
                      kappa: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distances (:func:`signed_distances`) and their Jacobian in (rho, theta, kappa)."""
    s, c = math.sin(theta), math.cos(theta)
    u = c * px + s * py
    w = -s * px + c * py - rho
    f = w - 0.5 * kappa * (u * u + w * w)
    q = np.sqrt(np.maximum(1.0 - 2.0 * kappa * f, 1e-12))
    one_q = 1.0 + q
    d = 2.0 * f / one_q
    dd_df = 2.0 / one_q + 2.0 * f * kappa / (q * one_q * one_q)
    dd_dk = 2.0 * f * f / (q * one_q * one_q)
    jac = np.empty((px.size, 3))
    jac[:, 0] = dd_df * -(1.0 - kappa * w)                   # df/drho
    jac[:, 1] = dd_df * -(u * (1.0 + kappa * rho))           # df/dtheta
    jac[:, 2] = dd_df * -0.5 * (u * u + w * w) + dd_dk        # df/dkappa, and d's own kappa
    return d, jac


def fit_curve(px: np.ndarray, py: np.ndarray, weights: np.ndarray, rho: float, theta: float,
              kappa: float, iterations: int) -> tuple[tuple[float, float, float], np.ndarray,
                                                      np.ndarray]:
    """Weighted Gauss-Newton on the exact distances: ((rho, theta, kappa), J^T W J, residuals)."""
    params = np.array([rho, theta, kappa], dtype=float)
    for _ in range(iterations):
        r, jac = distance_jacobian(px, py, *params)
        jw = jac * weights[:, None]
        try:
            delta = np.linalg.solve(jac.T @ jw + 1e-12 * np.eye(3), -(jw.T @ r))
        except np.linalg.LinAlgError:
            break
        params += delta
        if np.max(np.abs(delta)) < 1e-10:
            break
    r, jac = distance_jacobian(px, py, *params)
    return (float(params[0]), float(params[1]), float(params[2])), \
        jac.T @ (jac * weights[:, None]), r


def kasa_circle(px: np.ndarray, py: np.ndarray,
                weights: np.ndarray) -> tuple[float, float, float] | None:
    """Algebraic circle fit x^2 + y^2 + D x + E y + F = 0: (cx, cy, radius), None if degenerate."""
    a = np.column_stack((px, py, np.ones_like(px))) * np.sqrt(weights)[:, None]
    b = -(px * px + py * py) * np.sqrt(weights)
    try:
        (d, e, f), *_ = np.linalg.lstsq(a, b, rcond=None)
    except np.linalg.LinAlgError:
        return None
    cx, cy = -d / 2.0, -e / 2.0
    r2 = cx * cx + cy * cy - f
    if not (math.isfinite(r2) and r2 > 0.0):
        return None
    return float(cx), float(cy), math.sqrt(r2)


class CurveEstimator:
    """Stateful estimator: keeps the previous theta for the direction of travel."""

    def __init__(self, config: CurvatureConfig = CurvatureConfig()) -> None:
        self.config = config
        self._prev_theta: float | None = None
        self._kernel_size = 0
        self._kernel = None

    def reset(self) -> None:
        self._prev_theta = None

    def tape_width_px(self, intrinsics: CameraIntrinsics) -> float:
        """Return the expected tape width [px] in frames of this camera."""
        cfg = self.config
        if cfg.tape_width_px > 0.0:
            return cfg.tape_width_px
        return cfg.tape_width_m * 0.5 * (intrinsics.fx + intrinsics.fy) / cfg.camera_height

    def _flatten(self, gray: np.ndarray, width_px: float) -> np.ndarray:
        cfg = self.config
        img = np.ascontiguousarray(gray)  # uint8: OpenCV's fast morphology
        if cfg.smoothing_sigma > 0.0:
            img = cv2.GaussianBlur(img, (0, 0), cfg.smoothing_sigma)
        size = int(2 * round(1.5 * width_px) + 1)
        if size != self._kernel_size:
            self._kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (size, size))
            self._kernel_size = size
        if cfg.polarity != "auto":
            op = cv2.MORPH_BLACKHAT if cfg.polarity == "dark" else cv2.MORPH_TOPHAT
            return cv2.morphologyEx(img, op, self._kernel)
        # auto: the polarity whose brightest 0.5 % stands out more
        dark = cv2.morphologyEx(img, cv2.MORPH_BLACKHAT, self._kernel)
        light = cv2.morphologyEx(img, cv2.MORPH_TOPHAT, self._kernel)
        tail = [float(np.percentile(r[::4, ::4], 99.5)) - float(np.median(r[::4, ::4]))
                for r in (dark, light)]
        return dark if tail[0] >= tail[1] else light

    def process(self, gray: np.ndarray, intrinsics: CameraIntrinsics) -> CurveMeasurement:
        """Measure the tape's curve in one grey image (H x W uint8)."""
        cfg = self.config
        width_px = self.tape_width_px(intrinsics)
        resp = self._flatten(gray, width_px)
        # median and MAD of the response from its histogram (uint8)
        hist = np.bincount(resp[::2, ::2].ravel(), minlength=256).astype(np.float64)
        cdf = np.cumsum(hist) / hist.sum()
        median = float(np.searchsorted(cdf, 0.5))
        levels = np.arange(256, dtype=np.float64)
        dev = np.abs(levels - median)
        order = np.argsort(dev, kind="stable")
        mad = float(dev[order][np.searchsorted(np.cumsum(hist[order]) / hist.sum(), 0.5)])
        sigma = 1.4826 * max(mad, 0.5)
        # halfway between the background and the brightest 0.5 % (the tape covers ~1 % of a
        # frame): the floor texture's dark blotches have a heavy tail of their own
        high = float(np.searchsorted(cdf, 0.995))
        threshold = max(median + cfg.threshold_k * sigma, 0.5 * (median + high),
                        cfg.min_contrast)
        mask = (resp > threshold).astype(np.uint8)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        extent = np.maximum(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
        big = [k for k in range(1, count) if stats[k, cv2.CC_STAT_AREA] >= cfg.min_pixels
               and extent[k] >= 4.0 * width_px]  # elongated: tape, not a blotch
        if not big:
            return CurveMeasurement.none("no tape component")
        vs, us = np.nonzero(mask)
        lab = labels[vs, us]
        origin_px = intrinsics.image_plane_to_pixels(np.zeros((1, 2)))[0]
        radial = np.hypot(us - origin_px[0], vs - origin_px[1])
        # the largest component, or a comparable one (a second branch) nearer the optical axis
        largest = max(stats[k, cv2.CC_STAT_AREA] for k in big)
        big = [k for k in big if stats[k, cv2.CC_STAT_AREA] >= 0.3 * largest]
        best = min(big, key=lambda k: float(np.min(radial[lab == k])))
        keep = lab == best
        us, vs = us[keep], vs[keep]
        weights = resp[vs, us].astype(np.float64) - threshold * 0.5
        pts = intrinsics.pixels_to_image_plane(np.column_stack((us, vs)).astype(np.float64))
        return self._fit(pts[:, 0], pts[:, 1], weights.astype(np.float64), intrinsics, width_px)

    def _fit(self, px: np.ndarray, py: np.ndarray, w: np.ndarray,
             intrinsics: CameraIntrinsics, width_px: float) -> CurveMeasurement:
        cfg = self.config
        hint = self._prev_theta if self._prev_theta is not None else cfg.forward_direction
        r_all = np.hypot(px, py)
        k0 = int(np.argmin(r_all))
        centre = (px[k0], py[k0])  # nearest tape pixel: the first window
        params = None
        px_per_unit = 0.5 * (intrinsics.fx + intrinsics.fy)
        half_width = 0.5 * width_px / px_per_unit
        for _ in range(3):
            sel = np.hypot(px - centre[0], py - centre[1]) <= cfg.window
            if np.count_nonzero(sel) < cfg.min_pixels:
                return CurveMeasurement.none("too few tape pixels in the fit window",
                                             support=int(np.count_nonzero(sel)))
            sx, sy, sw = px[sel], py[sel], w[sel]
            starts = [params] if params is not None else self._initial(sx, sy, sw, hint)
            best = None
            for start in starts:  # the algebraic circle and the straight line: keep the better
                try:
                    fitted = fit_curve(sx, sy, sw, *start, cfg.iterations)
                except (ValueError, FloatingPointError, np.linalg.LinAlgError):
                    continue
                cost = float(np.sum(sw * fitted[2] ** 2))
                (f_rho, _, f_kappa), _, _ = fitted
                sane = all(map(math.isfinite, fitted[0])) and 1.0 + f_kappa * f_rho > 1e-3
                if sane and (best is None or cost < best[0]):
                    best = (cost, fitted)
            if best is None:
                return CurveMeasurement.none("curve fit failed")
            params, normal, resid = best[1]
            rho, theta, kappa = params
            if not all(map(math.isfinite, params)) or 1.0 + kappa * rho <= 1e-3:
                return CurveMeasurement.none("curve fit diverged (nearest point undefined)")
            new_centre = (-math.sin(theta) * rho, math.cos(theta) * rho)
            moved = math.hypot(new_centre[0] - centre[0], new_centre[1] - centre[1])
            centre = new_centre
            # the path's end: no tape near the fitted nearest point
            gap = float(np.min(np.hypot(px - centre[0], py - centre[1])))
            if gap > cfg.end_margin:
                return CurveMeasurement.none(f"path end: no tape within {gap:.3f} of the "
                                             "nearest point", path_end=True,
                                             support=int(sx.size))
            if moved < 1e-3:
                break
        rho, theta, kappa = params
        if abs(wrap_angle(theta - hint)) > math.pi / 2:
            # the same circle travelled the other way (Gauss-Newton may cross kappa = 0 and
            # end on the opposite orientation at the same cost): keep the direction of travel
            rho, theta, kappa = -rho, theta + math.pi, -kappa
            flip = np.diag([-1.0, 1.0, -1.0])
            normal = flip @ normal @ flip
        theta = wrap_angle(theta)  # the laws want the heading error in [-pi, pi)
        # confidence: support along the window's chord of tape, and the residual spread
        sw_sum = float(np.sum(sw))
        spread = math.sqrt(float(np.sum(sw * resid * resid)) / max(sw_sum, 1e-12))
        expected_spread = half_width / math.sqrt(3.0)  # uniform across the tape
        length = sx.size / width_px / px_per_unit  # tape length in the window [Im]
        coverage = min(1.0, length / cfg.window)  # tape over half the window's diameter: 1
        shape = min(1.0, 2.0 * expected_spread / max(spread, 1e-12))
        confidence = float(coverage * shape)
        dof = max(sx.size - 3, 1)
        variance = float(np.sum(sw * resid * resid)) / dof
        try:
            cov = np.linalg.inv(normal) * variance * width_px
        except np.linalg.LinAlgError:
            cov = np.full((3, 3), np.inf)
        self._prev_theta = theta
        return CurveMeasurement(True, rho, theta, kappa, confidence, cov, support=int(sx.size))

    @staticmethod
    def _initial(px, py, w, hint) -> list[tuple[float, float, float]]:
        """
        Return the starting points: the weighted principal axis (kappa 0) and the algebraic circle.

        The algebraic (Kasa) fit is biased towards small circles on nearly straight tape, the
        line is far from a tight bend: Gauss-Newton runs from both.
        """
        mx, my = np.average(px, weights=w), np.average(py, weights=w)
        cov = np.cov(np.vstack((px - mx, py - my)), aweights=w)
        evals, evecs = np.linalg.eigh(cov)
        tx, ty = evecs[:, 1]
        theta = math.atan2(ty, tx)
        if abs(wrap_angle(theta - hint)) > math.pi / 2:
            theta = wrap_angle(theta + math.pi)
        starts = [(-math.sin(theta) * mx + math.cos(theta) * my, theta, 0.0)]
        circle = kasa_circle(px, py, w)
        if circle is not None:
            try:
                starts.append(circle_to_features(*circle, hint))
            except ValueError:
                pass
        return starts
