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
The tape on the floor seen through any rigid mount -> the virtual camera's (rho, theta).

The believed mount (``mount.CameraExtrinsics``) and CameraInfo's intrinsics give the floor
homography (``mount.GroundProjection``); the tape found by ``line_detection.LineDetector`` is
mapped to the floor of ``base_link`` and reported as the features of the virtual downward
camera over the robot's centre (``mount.VirtualCamera``, gamma = 1 / virtual_height), so the
controller's laws apply unchanged (its camera_d = camera_beta = 0, gamma = 1 / h_virtual).

Only the floor between the nearest visible floor and ``max_lookahead`` metres ahead of
``base_link`` is searched. Two methods (bench/bench_mount.py measures both):

* ``points``: the LineDetector fits the tape in the (undistorted) camera image, restricted to
  that floor's rows and columns; the fitted line's end points are mapped to the floor. A
  floor line is a straight image line, and without roll every image row is one distance
  from the camera, so the tape's per-row centre is the image of its centre line.
* ``rectify``: a bird's-eye image of that floor (``cv2.warpPerspective``, or ``cv2.remap``
  for a distorted camera), ``resolution`` metres per pixel, in which the tape has a constant
  width; the LineDetector runs on it with the virtual camera's intrinsics.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

import cv2
import numpy as np

from ..geometry.camera import CameraIntrinsics
from .line_detection import DetectorConfig, LineDetector, LineMeasurement
from .line_detection.params import LINE_DETECTOR_PARAMETERS, LineDetectorSettings
from ..geometry.mount import CameraExtrinsics, GroundProjection, VirtualCamera, mount_specs
from ..parameters import ParameterSet, ParamSpec, merge_sets, pick
from ..validation import require_non_negative, require_positive

GROUND_METHODS = ("points", "rectify")


@dataclass(frozen=True)
class GroundDetectorConfig:
    """The believed mount and how the floor is searched."""

    enabled: bool = False                  # False: the paper's downward detector, unchanged
    extrinsics: CameraExtrinsics = CameraExtrinsics()  # believed mount in base_link
    virtual_height: float = 1.0            # h_v of the virtual camera [m]: gamma = 1 / h_v
    max_lookahead: float = 0.0             # [m] ahead of base_link; 0 = all the visible floor
    method: str = "rectify"
    resolution: float = 0.0025             # rectify: [m] per bird's-eye pixel
    tape_width: float = 0.05               # [m]
    image_width: int = 0                   # the calibration the mount is for; 0 = any
    image_height: int = 0

    def __post_init__(self) -> None:
        require_positive(virtual_height=self.virtual_height, resolution=self.resolution,
                         tape_width=self.tape_width)
        require_non_negative(max_lookahead=self.max_lookahead)
        if self.method not in GROUND_METHODS:
            raise ValueError(f"ground_method must be one of {GROUND_METHODS}, "
                             f"got {self.method!r}")
        if self.enabled and self.extrinsics.optical_axis[2] >= 0.0:
            raise ValueError(f"camera_pitch {self.extrinsics.pitch:.3f} rad (roll "
                             f"{self.extrinsics.roll:.3f}) looks up or level: the believed "
                             "mount's optical axis must point at the floor (pitch > 0 looks "
                             "down)")

    @property
    def virtual(self) -> VirtualCamera:
        """Return the virtual camera whose features are reported."""
        return VirtualCamera(self.virtual_height)


@dataclass(frozen=True)
class _Plan:
    """What one camera needs per frame (made once per CameraInfo)."""

    intrinsics: CameraIntrinsics
    detector: DetectorConfig
    roi: tuple[int, int, int, int]          # points: search box in the camera image
    proj: GroundProjection
    virtual_intrinsics: CameraIntrinsics | None = None   # rectify
    warp: np.ndarray | None = None          # rectify, undistorted camera: bird's-eye -> pixels
    maps: tuple[np.ndarray, np.ndarray] | None = None    # rectify, distorted camera
    valid: np.ndarray | None = None          # rectify: bird's-eye pixels the camera sees


class GroundLineDetector:
    """LineDetector on a tilted (any rigid) mount, reporting the virtual camera's features."""

    def __init__(self, config: GroundDetectorConfig, detector: DetectorConfig) -> None:
        self._config = config
        self._detector_config = detector
        self._inner = LineDetector(detector)
        self._plan: _Plan | None = None

    @property
    def config(self) -> GroundDetectorConfig:
        """Return the believed mount and search settings in use."""
        return self._config

    def reconfigure(self, config: GroundDetectorConfig, detector: DetectorConfig) -> None:
        """Apply new settings from the next frame (the plan is rebuilt; the tracking is kept)."""
        self._config, self._detector_config = config, detector
        self._plan = None

    def reset(self) -> None:
        """Forget the tracked line (the next frame uses forward_direction)."""
        self._inner.reset()

    # ---- set-up -------------------------------------------------------------------------
    def check_camera(self, intr: CameraIntrinsics) -> str:
        """'' when the believed mount fits this camera, else the reason (for one report)."""
        try:
            self._make_plan(intr)
        except ValueError as exc:
            return str(exc)
        return ""

    def _make_plan(self, intr: CameraIntrinsics) -> _Plan:
        if self._plan is not None and self._plan.intrinsics == intr:
            return self._plan
        cfg = self._config
        if cfg.image_width and (cfg.image_width, cfg.image_height) != (intr.width, intr.height):
            raise ValueError(f"the believed mount is for {cfg.image_width}x{cfg.image_height} "
                             f"images, CameraInfo says {intr.width}x{intr.height}")
        proj = GroundProjection(cfg.extrinsics, intr)
        near, far = proj.visible_ground_range()
        if cfg.max_lookahead == 0.0 and not math.isfinite(far):
            raise ValueError("the horizon is in view: set max_lookahead (the floor to search)")
        ahead = far if cfg.max_lookahead == 0.0 else proj.check_lookahead(cfg.max_lookahead)[1]
        x, y, floor = proj.pixel_ground_points(4)
        usable = floor & (x <= ahead)
        if not usable.any():
            raise ValueError(f"no floor within max_lookahead {ahead:.3f} m is in view")
        base = dataclasses.replace(self._detector_config, min_confidence=0.0)
        if cfg.method == "points":
            plan = self._points_plan(intr, proj, usable, base)
        else:
            plan = self._rectify_plan(intr, proj, near, ahead, y[usable], base)
        self._plan = plan
        return plan

    def _points_plan(self, intr: CameraIntrinsics, proj: GroundProjection, usable: np.ndarray,
                     base: DetectorConfig) -> _Plan:
        rows, cols = np.nonzero(usable)
        x0, y0 = max(int(cols.min()) * 4 - 2, 0), max(int(rows.min()) * 4 - 2, 0)
        x1 = min(int(cols.max()) * 4 + 6, intr.width)
        y1 = min(int(rows.max()) * 4 + 6, intr.height)
        # the tape's image width half way up the search box sets the flattening kernel: the
        # widest (nearest) one would make the tape fill the histogram and miss the far part
        u, v = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        (point,), _ = proj.pixels_to_ground(np.array([[u, v]]))
        half = 0.5 * self._config.tape_width
        ends = proj.ground_to_pixels(np.array([point + (0.0, half), point - (0.0, half)]))
        width_px = float(np.clip(np.hypot(*(ends[0] - ends[1])), 1.0, 200.0))
        roi = (x0, y0, x1 - x0, y1 - y0)
        detector = dataclasses.replace(base, roi=roi, tape_width_px=width_px)
        return _Plan(intr, detector, roi, proj)

    def _rectify_plan(self, intr: CameraIntrinsics, proj: GroundProjection, near: float,
                      ahead: float, ys: np.ndarray, base: DetectorConfig) -> _Plan:
        cfg = self._config
        res = cfg.resolution
        y_left = float(np.max(np.abs(ys))) + res
        width = int(math.ceil(2.0 * y_left / res))
        height = int(math.ceil((ahead - near) / res))
        if width * height > 4_000_000:
            raise ValueError(f"bird's-eye image {width}x{height} px: raise ground_resolution")
        h_v = cfg.virtual_height
        virtual = CameraIntrinsics(width, height, h_v / res, h_v / res, y_left / res, ahead / res)
        # bird's-eye pixel (u, v) -> floor (ahead - v res, y_left - u res)
        to_ground = np.array([[0.0, -res, ahead], [-res, 0.0, y_left], [0.0, 0.0, 1.0]])
        u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height,
                                                                         dtype=np.float64))
        ground = np.column_stack((ahead - v.ravel() * res, y_left - u.ravel() * res))
        n, front = proj.ground_to_normalized_points(ground)
        px = intr.normalized_to_pixels(np.where(front[:, None], n, 0.0))
        valid = (front & (px[:, 0] >= 0) & (px[:, 0] <= intr.width - 1) & (px[:, 1] >= 0)
                 & (px[:, 1] <= intr.height - 1)).reshape(height, width)
        detector = dataclasses.replace(base, roi=(0, 0, 0, 0),
                                       tape_width_px=float(np.clip(cfg.tape_width / res, 1, 200)))
        if intr.has_distortion:
            maps = (px[:, 0].reshape(height, width).astype(np.float32),
                    px[:, 1].reshape(height, width).astype(np.float32))
            return _Plan(intr, detector, (0, 0, 0, 0), proj, virtual, maps=maps, valid=valid)
        warp = intr.k_matrix @ proj.ground_to_normalized @ to_ground
        return _Plan(intr, detector, (0, 0, 0, 0), proj, virtual, warp=warp, valid=valid)

    # ---- frames -------------------------------------------------------------------------
    def process(self, image: np.ndarray, intrinsics: CameraIntrinsics,
                stamp: float | None = None, channel_order: str = "rgb") -> LineMeasurement:
        """
        Measure the virtual camera's (rho, theta) of the tape in ``image`` (8-bit grey or colour).

        Like ``LineDetector.process``; ``endpoints_px`` stay in the camera image (for the
        debug drawing).
        """
        try:
            plan = self._make_plan(intrinsics)
        except ValueError as exc:
            return LineMeasurement.none(f"believed mount: {exc}")
        self._inner.config = plan.detector
        if plan.virtual_intrinsics is None:
            found = self._inner.process(image, intrinsics, stamp, channel_order)
            result = self._points_result(found, plan) if found.found else found
        else:
            result = self._rectified_result(image, plan, stamp, channel_order)
        if result.found and result.confidence < self._detector_config.min_confidence:
            return LineMeasurement.none(f"confidence {result.confidence:.2f} < min_confidence",
                                        **_diagnostics(result))
        return result

    def rectified(self, image: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        """Return the bird's-eye image (rectify method) of a frame: for inspection and tests."""
        plan = self._make_plan(intrinsics)
        if plan.virtual_intrinsics is None:
            raise ValueError("ground_method 'points' makes no bird's-eye image")
        return self._warp(image, plan)

    def _refine(self, rect: np.ndarray, plan: _Plan, ends: np.ndarray
                ) -> tuple[np.ndarray, float] | None:
        cfg = plan.detector
        fit = _centre_line_fit(rect, plan.valid, ends, cfg.tape_width_px, cfg.polarity,
                               cfg.min_contrast)
        if fit is None:
            return None
        # a refinement that left the detected tape (e.g. a colour tape of the floor's luma)
        d = (ends[1] - ends[0]) / max(float(np.hypot(*(ends[1] - ends[0]))), 1e-12)
        off = (fit[0] - ends) @ np.array([-d[1], d[0]])
        return fit if np.max(np.abs(off)) <= 0.5 * cfg.tape_width_px else None

    @staticmethod
    def _warp(image: np.ndarray, plan: _Plan) -> np.ndarray:
        vi = plan.virtual_intrinsics
        if plan.maps is not None:
            out = cv2.remap(image, plan.maps[0], plan.maps[1], cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_REPLICATE)
        else:
            out = cv2.warpPerspective(image, plan.warp, (vi.width, vi.height),
                                      flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                      borderMode=cv2.BORDER_REPLICATE)
        # outside the view: the floor's median level, so that no edge is made there
        out[~plan.valid] = np.median(out[plan.valid], axis=0).astype(np.uint8)
        return out

    def _points_result(self, found: LineMeasurement, plan: _Plan) -> LineMeasurement:
        ground, hits = plan.proj.pixels_to_ground(np.array(found.endpoints_px))
        if not hits.all():
            return LineMeasurement.none("the tape's end is above the horizon",
                                        **_diagnostics(found))
        rho, theta = self._config.virtual.features_from_ground_points(ground[0], ground[1])
        return dataclasses.replace(found, rho=rho, theta=theta)

    def _rectified_result(self, image: np.ndarray, plan: _Plan, stamp: float | None,
                          channel_order: str) -> LineMeasurement:
        vi = plan.virtual_intrinsics
        rect = self._warp(image, plan)
        found = self._inner.process(rect, vi, stamp, channel_order)
        if not found.found:
            return found
        gray = rect if rect.ndim == 2 else cv2.cvtColor(
            rect, cv2.COLOR_RGB2GRAY if channel_order == "rgb" else cv2.COLOR_BGR2GRAY)
        fit = self._refine(gray, plan, np.array(found.endpoints_px, dtype=float))
        if fit is None:
            return LineMeasurement.none("too few tape cross-sections on the detected line",
                                        **_diagnostics(found))
        # The confidence is the cross-sections' evidence: the detector's is calibrated on
        # the downward camera's images, not on bird's-eye ones (docs/camera_mount.md)
        refined, evidence = fit
        rho, theta = self._config.virtual.features_from_ground_points(
            *(self._config.virtual.height * vi.pixels_to_image_plane(refined)))
        found = dataclasses.replace(found, rho=rho, theta=theta, confidence=evidence,
                                    endpoints_px=(tuple(refined[0]), tuple(refined[1])))
        ends = self._config.virtual.height * np.array(
            vi.pixels_to_image_plane(np.array(found.endpoints_px)))  # floor, base_link
        ends_px = plan.proj.ground_to_pixels(ends) if np.all(
            plan.proj.ground_to_normalized_points(ends)[1]) else None
        return dataclasses.replace(found, endpoints_px=None if ends_px is None else
                                   (tuple(ends_px[0]), tuple(ends_px[1])))


def _centre_line_fit(rect: np.ndarray, valid: np.ndarray, ends: np.ndarray, width: float,
                     polarity: str, min_contrast: float
                     ) -> tuple[np.ndarray, float] | None:
    """
    Fit the tape's centre line from its cross-sections along the line through ``ends``.

    Scan lines are the rows (or the columns, for a mostly horizontal line) of the bird's-eye
    image, over the whole visible chord; each cross-section of the tape is symmetric about
    the centre line, so its contrast-weighted centre is unbiased, also where the view's edge
    cuts the tape slantwise (a principal axis of such a parallelogram is not). A section
    shows the tape when its core is darker (lighter) than its surroundings by more than
    ``min_contrast`` and four noise sigmas; a straight least-squares fit of those centres,
    outliers dropped. Returns the two ends moved onto the fit and the evidence: the fraction
    of the chord's complete sections that show the tape on the fitted line (None when fewer
    than 10 do). ``polarity`` "auto": the tape is darker when its sections mostly are.
    """
    d = ends[1] - ends[0]
    by_rows = abs(d[1]) >= abs(d[0])
    img, ok = (rect, valid) if by_rows else (rect.T, valid.T)
    (a0, b0), (a1, b1) = (ends if by_rows else ends[:, ::-1])  # a: along scan, b: scan index
    if b1 == b0:
        return None
    slope = (a1 - a0) / (b1 - b0)
    half = int(math.ceil(1.5 * width * math.hypot(1.0, slope)))
    inner = 0.5 * width * math.hypot(1.0, slope) + 1.0
    n_scan, n_along = img.shape
    b = np.arange(n_scan)
    c = a0 + slope * (b - b0)
    lo = np.round(c).astype(int) - half
    inside = (lo >= 0) & (lo + 2 * half + 1 <= n_along)
    b, c, lo = b[inside], c[inside], lo[inside]
    cols = lo[:, None] + np.arange(2 * half + 1)[None, :]  # one window per scan line
    complete = ok[b[:, None], cols].all(axis=1)
    b, c, cols = b[complete], c[complete], cols[complete]
    if len(b) < 10:
        return None
    prof = img[b[:, None], cols].astype(np.float64)
    core = np.abs(cols - c[:, None]) <= inner
    if core.all() or not core.any():
        return None
    ring = np.where(core, np.nan, prof)
    background = np.nanmedian(ring, axis=1)
    noise = 1.4826 * np.nanmedian(np.abs(ring - background[:, None]), axis=1)
    contrast = background[:, None] - prof  # > 0 on a dark tape
    dark = polarity == "dark" or (polarity == "auto" and float(np.median(contrast[core])) > 0.0)
    signed = contrast if dark else -contrast
    wgt = np.clip(signed, 0.0, None) * core
    total = wgt.sum(axis=1)
    level = np.sum(signed * core, axis=1) / core.sum(axis=1)
    tape = (total > 0.0) & (level > np.maximum(min_contrast, 4.0 * noise))
    if tape.sum() < 10:
        return None
    bi = b[tape].astype(np.float64)
    ci = (wgt * cols).sum(axis=1)[tape] / total[tape]
    keep = np.ones(len(bi), bool)
    for _ in range(3):  # least squares with outlying cross-sections (texture blobs) dropped
        coef = np.polyfit(bi[keep], ci[keep], 1)
        res = ci - np.polyval(coef, bi)
        mad = float(np.median(np.abs(res[keep]))) + 1e-6
        keep = np.abs(res) <= 4.0 * 1.4826 * mad + 0.25
        if keep.sum() < 10:
            return None
    b_ends = np.array([b0, b1], dtype=np.float64)
    out = np.column_stack((np.polyval(coef, b_ends), b_ends))
    return (out if by_rows else out[:, ::-1]), float(keep.sum()) / len(b)


def _diagnostics(m: LineMeasurement) -> dict[str, Any]:
    """Return the diagnostic fields of a measurement (for a 'no line' that keeps them)."""
    return {f.name: getattr(m, f.name) for f in dataclasses.fields(m)
            if f.name not in ("found", "rho", "theta", "confidence", "reason")}


# ---- parameters (merged into the line_detector node's set) ------------------------------
_G = GroundDetectorConfig()
_E = CameraExtrinsics()
GROUND_NAMES = ("ground_projection", "camera_d", "camera_phi", "camera_beta", "camera_pitch",
                "camera_roll", "virtual_camera_height", "max_lookahead", "ground_method",
                "ground_resolution", "mount_image_width", "mount_image_height")
# shared with the detector's own parameters: the camera's height and the tape's width
SHARED_NAMES = ("camera_height", "tape_width_m")
_SHARED_DEFAULTS = {"camera_height": _E.z, "tape_width_m": _G.tape_width}


def build_ground_config(values: Mapping[str, Any]) -> GroundDetectorConfig:
    """
    Build the GroundDetectorConfig of the values of :data:`GROUND_PARAMETERS`.

    The believed height and the tape width are the detector's ``camera_height`` and
    ``tape_width_m`` (the paper's defaults when absent).
    """
    values = {**_SHARED_DEFAULTS, **values}
    d, phi = values["camera_d"], values["camera_phi"]
    extrinsics = CameraExtrinsics(d * math.cos(phi), d * math.sin(phi), values["camera_height"],
                                  values["camera_roll"], values["camera_pitch"],
                                  values["camera_beta"])
    return GroundDetectorConfig(values["ground_projection"], extrinsics,
                                values["virtual_camera_height"], values["max_lookahead"],
                                values["ground_method"], values["ground_resolution"],
                                values["tape_width_m"], values["mount_image_width"],
                                values["mount_image_height"])


GROUND_PARAMETERS: ParameterSet[GroundDetectorConfig] = ParameterSet((
    ParamSpec("ground_projection", _G.enabled, "map the tape to the floor with the believed "
              "mount and publish the virtual downward camera's features (any rigid mount; "
              "the mount's height is camera_height, the tape's width tape_width_m); false = "
              "the paper's downward camera", read_only=True),
    *mount_specs("camera_d", "camera_phi", "camera_beta", "camera_pitch", "camera_roll",
                 "virtual_camera_height", read_only=True),
    ParamSpec("max_lookahead", _G.max_lookahead, "search the floor up to this far ahead of "
              "base_link; 0 = all the visible floor", "m", 0.0, 100.0, read_only=True),
    ParamSpec("ground_method", _G.method, "points: fit in the image, map the line; rectify: "
              "fit in a bird's-eye image", choices=GROUND_METHODS, read_only=True),
    ParamSpec("ground_resolution", _G.resolution, "rectify: floor size of a bird's-eye pixel",
              "m", 1e-4, 0.1, read_only=True),
    ParamSpec("mount_image_width", 0, "image width the believed mount is for; 0 = any", "px",
              0, 100000, read_only=True),
    ParamSpec("mount_image_height", 0, "image height the believed mount is for; 0 = any",
              "px", 0, 100000, read_only=True),
), build_ground_config)


@dataclass(frozen=True)
class MountedDetectorSettings:
    """The line_detector node's settings: the detector's and the believed mount's."""

    detector: LineDetectorSettings
    ground: GroundDetectorConfig


def _node_parameters() -> ParameterSet[MountedDetectorSettings]:
    names = LINE_DETECTOR_PARAMETERS.names

    def build(values: Mapping[str, Any]) -> MountedDetectorSettings:
        return MountedDetectorSettings(
            LINE_DETECTOR_PARAMETERS.builder(pick(values, names)),
            build_ground_config(pick(values, GROUND_NAMES + SHARED_NAMES)))

    return merge_sets(LINE_DETECTOR_PARAMETERS, GROUND_PARAMETERS, builder=build)


# What the line_detector node declares: the detector's parameters and the believed mount's.
NODE_PARAMETERS: ParameterSet[MountedDetectorSettings] = _node_parameters()
