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

"""Is a line tape? Cross-sections across it, and floor structure (parallel twins, grids)."""
from __future__ import annotations

import math

import cv2
import numpy as np

from ...geometry.camera import CameraIntrinsics
from .camera_plan import CameraPlan, to_distorted
from .channels import FrameImages
from .numeric import median_1d, quantiles, row_nanmedian
from .search import Hypothesis


# Logistic calibration of the confidence (bench/bench_detector_floors.py --fit on the dev seed):
# intercept, then the weights of measure_evidence's features in CALIBRATION_FEATURES order.
CALIBRATION_FEATURES = ("edge_pairs", "log_cnr", "width_dev", "wander", "log_length", "coverage")
CALIBRATION = (-4.693, 3.705, 0.113, -10.194, -33.725, 1.419, 2.349)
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


def measure_evidence(plan: CameraPlan, frame: FrameImages, hyp: Hypothesis, img: np.ndarray,
                     centre: np.ndarray, direction: np.ndarray, proj: np.ndarray, lo: float,
                     hi: float, intr: CameraIntrinsics) -> tuple[dict, tuple | None]:
    """
    Test cross-sections of the channel along the line for a tape of the expected width.

    At up to 24 positions where the line has tape pixels, 33 samples across (+-2 widths):
    the core (+-0.25 w) against both sides (1.1-2 w out). A tape has both edges (a shadow or
    a lighting step has one), the expected width (a seam or a grout line is narrower, a plank
    wider) and stays on the line; the sides' variation is the noise the contrast is judged by.
    """
    w = plan.width_px
    k = int(min(max((hi - lo) / w, 4), 24))     # lo, hi: proj's extremes
    pos = quantiles(proj, (np.arange(k) + 0.5) / k)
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
    medians = row_nanmedian(segments.reshape(-1, 8), counts[valid].ravel()).reshape(-1, 3)
    core = medians[:, 0]
    left = np.where(okl, medians[:, 1], np.nan)
    right = np.where(okr, medians[:, 2], np.nan)
    both = okl & okr
    c_min = np.fmin(sign * (left - core), sign * (right - core))
    diff = (left - right)[both]
    sig_lr = (1.4826 * median_1d(np.abs(diff - median_1d(diff))) / math.sqrt(2.0)
              if len(diff) >= 3 else 0.0)
    dev = np.concatenate((prof[:, :8] - left[:, None], prof[:, 25:] - right[:, None]), axis=1)
    dev = np.abs(dev[~np.isnan(dev)])
    sig_in = 1.4826 * median_1d(dev) if len(dev) else 0.0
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
    cnr = median_1d(c_min) / sigma
    full = pair & both
    if np.count_nonzero(full) >= 3:
        width_med = median_1d(width[full])
        width_dev = abs(math.log(max(width_med, 0.25 * w) / w))
        wander = median_1d(np.abs(mid[full])) / w
    elif np.count_nonzero(both) >= 3:
        width_med = median_1d(width[both])
        width_dev = abs(math.log(max(width_med, 0.25 * w) / w))
        wander = median_1d(np.abs(mid[both])) / w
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


def has_parallel_twin(plan: CameraPlan, detect: np.ndarray, centre: np.ndarray,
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
    prof, inside = _sample(plan, detect, px, py, intr)
    valid = np.count_nonzero(inside, axis=0) >= len(pos) // 2
    near = np.flatnonzero(np.abs(t) <= 0.5 * w)
    if not valid[near].any():
        return False
    prof[~inside] = np.nan
    level = np.full(len(t), np.nan)
    level[valid] = row_nanmedian(prof[:, valid].T)
    main = int(near[0] + np.argmax(np.where(np.isnan(level[near]), -np.inf, level[near])))
    height = level[main]
    if not height > 0.0:
        return False
    runs = _runs_above(level, main, 0.5 * height)
    main_width = runs[1] - runs[0]
    last = len(t) - 1
    for i in np.flatnonzero((level >= _TWIN_CONTRAST * height) & (np.abs(t) >= _TWIN_GAP * w)):
        if not level[i] >= max(level[max(i - 1, 0)], level[min(i + 1, last)]):
            continue   # not a local maximum
        a, b = _runs_above(level, i, 0.5 * level[i])
        if a <= runs[1] and b >= runs[0]:
            continue   # the line's own peak
        if 1.0 / _TWIN_WIDTH <= (b - a) / main_width <= _TWIN_WIDTH:
            return True
    return _crosses_a_grid(plan, detect, centre, direction, lo, hi, intr,
                           float(height), main_width * step)


def _crosses_a_grid(plan: CameraPlan, detect: np.ndarray, centre: np.ndarray,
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
    prof, inside = _sample(plan, detect, px, py, intr)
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


def _sample(plan: CameraPlan, img: np.ndarray, px: np.ndarray, py: np.ndarray,
            intr: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``img`` (at the processing resolution) at undistorted full-resolution points.

    (values, whether each point is in the image); points outside get the border's values.
    """
    if intr.has_distortion:
        d = to_distorted(np.column_stack((px.ravel(), py.ravel())), intr)
        px, py = d[:, 0].reshape(px.shape), d[:, 1].reshape(py.shape)
    mx = ((px - plan.roi[0]) / plan.scale).astype(np.float32)
    my = ((py - plan.roi[1]) / plan.scale).astype(np.float32)
    h, wd = img.shape[:2]
    inside = (mx >= 0) & (mx <= wd - 1) & (my >= 0) & (my <= h - 1)
    return cv2.remap(img, mx, my, cv2.INTER_LINEAR).astype(np.float32), inside


def _runs_above(level: np.ndarray, i: int, floor: float) -> tuple[int, int]:
    """Return the run of samples around ``i`` whose level is >= ``floor``: [start, end)."""
    a = i
    while a > 0 and level[a - 1] >= floor:
        a -= 1
    b = i + 1
    while b < len(level) and level[b] >= floor:
        b += 1
    return a, b
