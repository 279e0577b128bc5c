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

"""Line fits and robust statistics on point arrays, bit for bit numpy's, at less overhead."""
from __future__ import annotations

import math

import numpy as np


# Points are C-contiguous N x 2 float64 arrays. numpy's loops over their 2-long rows cost ~5x
# the arithmetic, so the helpers below do the same operations through a complex128 view (one
# number per point: its parts are added and subtracted independently, bit for bit the same).
def minus_point(pts: np.ndarray, c: np.ndarray | tuple) -> np.ndarray:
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


def weighted_axis(pts: np.ndarray, w: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """
    Weighted total least squares line.

    Centroid, unit direction, rms perpendicular distance (principal axis of the 2x2 scatter
    matrix, in closed form), and the points relative to the centroid.
    """
    if w is None:
        n = len(pts)
        c = _column_sums(pts) / n     # = pts.mean(axis=0), without its overhead
        d = minus_point(pts, c)
        dx, dy = d[:, 0], d[:, 1]
        sxx, syy, sxy = (dx @ dx) / n, (dy @ dy) / n, (dx @ dy) / n
    else:
        sw = w.sum()
        c = (w @ pts) / sw
        d = minus_point(pts, c)
        dx, dy = d[:, 0], d[:, 1]
        wd0, wd1 = w * dx, w * dy
        sxx, syy, sxy = (wd0 @ dx) / sw, (wd1 @ dy) / sw, (wd0 @ dy) / sw
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    half_trace, root = 0.5 * (sxx + syy), math.hypot(0.5 * (sxx - syy), sxy)
    return (c, np.array([math.cos(angle), math.sin(angle)]),
            math.sqrt(max(half_trace - root, 0.0)), d)


def support_and_extent(proj: np.ndarray, bin_px: float) -> tuple[float, float, float]:
    """Length covered by points (occupied bins x bin size) and the extreme projections."""
    lo, hi = float(proj.min()), float(proj.max())
    occupied = np.count_nonzero(np.bincount(((proj - lo) * (1.0 / bin_px)).astype(np.int64)))
    return occupied * bin_px, lo, hi


def straight_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Least-squares y = a + b x: (a, b, residuals); np.polyfit's result, 10x cheaper."""
    xm, ym = x.mean(), y.mean()
    dx = x - xm
    sxx = float(dx @ dx)
    b = float(dx @ (y - ym)) / sxx if sxx > 0.0 else 0.0
    a = float(ym - b * xm)
    return a, b, y - (a + b * x)


def chord_length(centre: np.ndarray, direction: np.ndarray,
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


def row_nanmedian(a: np.ndarray, n: np.ndarray | None = None) -> np.ndarray:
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


def quantiles(a: np.ndarray, q: np.ndarray) -> np.ndarray:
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


def median_1d(a: np.ndarray) -> float:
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


def catmull_rom(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Catmull-Rom interpolation of the 4 samples on the last axis of ``p`` at fraction t."""
    p0, p1, p2, p3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    return p1 + 0.5 * t * (p2 - p0 + t * (2 * p0 - 5 * p1 + 4 * p2 - p3
                                          + t * (3 * (p1 - p2) + p3 - p0)))
