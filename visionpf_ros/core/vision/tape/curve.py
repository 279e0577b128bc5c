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
Stage 4: the robust low-order curve through a tape's centre points.

The centreline is a polynomial d(s) of the distance s along its principal direction (the
chord): an arc that turns by up to about 120 deg, an S-bend and a straight tape are all
single-valued there. Points are weighted by their response and re-weighted (Tukey's biweight)
against outliers; the degree rises only while it cuts the residual.
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.linalg import _umath_linalg   # LAPACK's gufuncs, as np.linalg calls them


@dataclass(frozen=True)
class Centreline:
    """A fitted centreline: d(s) = polyval(coeffs, s) in the frame (origin, tangent, normal)."""

    origin: np.ndarray    # (2,)
    tangent: np.ndarray   # (2,) unit, the chord's direction
    coeffs: np.ndarray    # polynomial in s, highest power first
    s_range: tuple[float, float]
    residual: float       # robust RMS distance of the points from the curve
    inlier_fraction: float

    def sample(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Return ``count`` points evenly spread along s and their unit tangents."""
        s = linspace(self.s_range[0], self.s_range[1], count)
        coeffs = self.coeffs
        d = polyval(coeffs, s)
        # np.polyder's coefficients
        slope = polyval(coeffs[:-1] * _falling(len(coeffs) - 1), s) if len(coeffs) > 1 \
            else np.zeros_like(s)
        n = np.array([-self.tangent[1], self.tangent[0]])
        pts = self.origin + s[:, None] * self.tangent + d[:, None] * n
        tan = self.tangent[None, :] + slope[:, None] * n[None, :]
        return pts, tan / _norms(tan)

    def corrected(self, points: np.ndarray, degree: int = 1) -> 'Centreline':
        """Return the curve moved onto ``points`` by a low-order correction of its offset."""
        n = np.array([-self.tangent[1], self.tangent[0]])
        rel = np.asarray(points, float) - self.origin
        s, d = rel @ self.tangent, rel @ n
        degree = min(degree, len(s) // 4)              # four stations a coefficient
        corr = np.polyfit(s, d - polyval(self.coeffs, s), degree)
        size = max(len(corr), len(self.coeffs))
        # np.pad's zeros in front of each, then their sum
        mine, theirs = np.zeros(size), np.zeros(size)
        mine[size - len(self.coeffs):] = self.coeffs
        theirs[size - len(corr):] = corr
        # dataclasses.replace's, for less
        return Centreline(self.origin, self.tangent, mine + theirs, self.s_range, self.residual,
                          self.inlier_fraction)

    def length(self) -> float:
        """Return the arc length of the fitted curve."""
        pts, _ = self.sample(32)
        return float(_norms(pts[1:] - pts[:-1])[:, 0].sum())


def _norms(vectors: np.ndarray) -> np.ndarray:
    """Return np.linalg.norm(vectors, axis=-1, keepdims=True) of 2-vectors (its sums)."""
    x, y = vectors[..., 0:1], vectors[..., 1:2]
    return np.sqrt(x * x + y * y)


@lru_cache(maxsize=16)
def _counts(num: int) -> np.ndarray:
    """Return np.arange(num) as floats (read only, cached)."""
    counts = np.arange(num, dtype=float)
    counts.flags.writeable = False
    return counts


@lru_cache(maxsize=16)
def _falling(top: int) -> np.ndarray:
    """Return np.arange(top, 0, -1) (read only, cached): the powers' factors of a derivative."""
    factors = np.arange(top, 0, -1)
    factors.flags.writeable = False
    return factors


@lru_cache(maxsize=16)
def _powers(top: int) -> np.ndarray:
    """Return np.arange(top, -1, -1) (read only, cached): a polynomial's powers, highest first."""
    powers = np.arange(top, -1, -1)
    powers.flags.writeable = False
    return powers


def linspace(start: float, stop: float, num: int) -> np.ndarray:
    """Return np.linspace's ``num`` >= 2 floats from start to stop (its steps, no wrappers)."""
    start, stop = float(start), float(stop)
    delta = stop - start
    step = delta / (num - 1)
    if step == 0:                  # numpy's order for a denormal step
        y = _counts(num) / (num - 1) * delta
    else:
        y = _counts(num) * step
    y += start
    y[-1] = stop
    return y


@lru_cache(maxsize=8)
def unit_steps(num: int) -> np.ndarray:
    """Return np.linspace(0, 1, num) (read only, cached)."""
    steps = linspace(0.0, 1.0, num)
    steps.flags.writeable = False
    return steps


def _singular(*_):
    raise np.linalg.LinAlgError('Singular matrix')


def _unconverged(*_):
    raise np.linalg.LinAlgError('Eigenvalues did not converge')


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return np.linalg.solve(a, b) of a float matrix and vector (its LAPACK call and errors)."""
    with np.errstate(call=_singular, invalid='call', over='ignore', divide='ignore',
                     under='ignore'):
        return _umath_linalg.solve1(a, b, signature='dd->d')


def _eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return np.linalg.eigh(a) of a float symmetric matrix (its LAPACK call and errors)."""
    with np.errstate(call=_unconverged, invalid='call', over='ignore', divide='ignore',
                     under='ignore'):
        return _umath_linalg.eigh_lo(a, signature='d->dd')


@lru_cache(maxsize=8)
def _ridge(size: int) -> np.ndarray:
    """Return the small ridge added to a normal matrix of ``size`` (read only)."""
    ridge = 1e-9 * np.eye(size)
    ridge.flags.writeable = False
    return ridge


def _weighted_poly(vander, d, w):
    """Return the weighted least-squares polynomial of the powers in ``vander``'s columns."""
    a = vander.T @ (vander * w[:, None])
    b = vander.T @ (w * d)
    try:
        return _solve(a + _ridge(len(a)), b)
    except np.linalg.LinAlgError:
        return np.zeros(len(a))


def polyval(coeffs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Return numpy's polyval for a float array: the same Horner steps, without its wrappers."""
    y = np.zeros(x.shape, x.dtype)     # np.zeros_like's, without its copy
    for c in coeffs.tolist():      # in place: the same products and sums, no new arrays
        y *= x
        y += c
    return y


def _median(values: np.ndarray) -> float:
    """Return the median of a 1-D array (np.median's value, without its generality)."""
    n = len(values)
    half = n // 2
    part = np.partition(values, half)
    if n % 2:
        return float(part[half])
    # the next lower order statistic is the largest below the rank (one selection, not two)
    return float((part[:half].max() + part[half]) / 2)


def _bins(s, d, w, count):
    """
    Return the median point of each of ``count`` bins along s and the bins' weights.

    Medians, not means: an outlier inside a bin does not move it.
    """
    if len(s) <= count:
        return s, d, w
    edges = linspace(s.min(), s.max() + 1e-9, count + 1)
    idx = np.searchsorted(edges, s, side='right') - 1
    order = np.lexsort((d, idx))
    starts = np.searchsorted(idx[order], np.arange(count))
    sizes = np.diff(np.append(starts, len(s)))
    full = sizes > 0
    mid = order[starts[full] + sizes[full] // 2]
    return s[mid], d[mid], np.bincount(idx, weights=w, minlength=count)[full]


def fit_centreline(points: np.ndarray, weights: np.ndarray, max_degree: int = 3,
                   degree_gain: float = 0.8, robust_k: float = 2.5, iterations: int = 4,
                   min_residual: float = 0.3, bins: int = 48) -> Centreline:
    """
    Fit a robust polynomial centreline through (N, 2) points (any units) with weights.

    The points are first reduced to the medians of bins along the chord. The highest degree
    (at most one per five bins) is fitted with Tukey's biweight; the lowest degree whose
    residual, under those weights, is within 1 / ``degree_gain`` of it is kept.
    """
    pts = np.asarray(points, float)
    w0 = np.maximum(np.asarray(weights, float), 1e-9)
    # np.average(pts, axis=0, weights=w0) without its checks (the same sums)
    origin = (pts * w0[:, None]).sum(axis=0) / w0[:, None].sum(axis=0)
    rel = pts - origin
    cov = (rel * w0[:, None]).T @ rel
    tangent = _eigh(cov)[1][:, 1]
    normal = np.array([-tangent[1], tangent[0]])
    s_all = rel @ tangent
    s, d, w = _bins(s_all, rel @ normal, w0, bins)
    span = max(float(np.abs(s).max()), 1e-9)
    unit = s / span                                   # well conditioned powers
    top = int(min(max_degree, max(len(s) // 5 - 1, 0)))   # five points a coefficient
    # the powers once: a lower degree's are the last columns of the highest's
    vander = unit[:, None] ** _powers(top)[None, :]
    weights = w
    coeffs = _weighted_poly(vander, d, weights)
    for _ in range(iterations):
        r = d - polyval(coeffs, unit)
        scale = max(1.4826 * _median(np.abs(r)), min_residual)
        u = np.minimum(np.maximum(r / (robust_k * scale), -1.0), 1.0)
        weights = w * (1.0 - u * u) ** 2 + 1e-12
        coeffs = _weighted_poly(vander, d, weights)

    def rms(c):
        r = d - polyval(c, unit)
        return float(np.sqrt((r * r * weights).sum() / weights.sum()))
    best, best_rms = coeffs, rms(coeffs)
    for degree in range(top - 1, -1, -1):
        c = _weighted_poly(np.ascontiguousarray(vander[:, top - degree:]), d, weights)
        if rms(c) * degree_gain > best_rms:
            break
        best = c
    best = best / span ** _powers(len(best) - 1)
    inlier = weights > 0.1 * w
    # the extent: every point near the curve
    r_all = np.abs(rel @ normal - polyval(best, s_all))
    near = r_all <= robust_k * max(1.4826 * _median(r_all), min_residual)
    s_in = s_all[near] if near.any() else s_all
    return Centreline(origin, tangent, best, (float(s_in.min()), float(s_in.max())),
                      best_rms, float((inlier * w).sum() / w.sum()))


def line_fits(points: list[np.ndarray], weights: list[np.ndarray]) -> list[Centreline]:
    """Fit weighted principal-axis lines to many point sets at once (a first, cheap look)."""
    sizes = np.array([len(p) for p in points])
    lab = np.repeat(np.arange(len(points)), sizes)
    pts = np.vstack(points)
    w = np.maximum(np.concatenate(weights), 1e-9)
    n = len(points)

    def total(x):
        return np.bincount(lab, weights=x, minlength=n)
    sw = total(w)
    mean = np.column_stack((total(w * pts[:, 0]), total(w * pts[:, 1]))) / sw[:, None]
    rel = pts - mean[lab]
    cxx, cyy = total(w * rel[:, 0] ** 2), total(w * rel[:, 1] ** 2)
    cxy = total(w * rel[:, 0] * rel[:, 1])
    angle = 0.5 * np.arctan2(2 * cxy, cxx - cyy)
    tangent = np.column_stack((np.cos(angle), np.sin(angle)))
    s = np.einsum('ij,ij->i', rel, tangent[lab])
    d = rel[:, 0] * -tangent[lab, 1] + rel[:, 1] * tangent[lab, 0]
    residual = np.sqrt(total(w * d * d) / sw)
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    s_min, s_max = np.minimum.reduceat(s, starts), np.maximum.reduceat(s, starts)
    return [Centreline(mean[i], tangent[i], np.zeros(2), (float(s_min[i]), float(s_max[i])),
                       float(residual[i]), 1.0) for i in range(n)]


def sample_many(curves: list[Centreline], count: int) -> tuple[np.ndarray, np.ndarray]:
    """Return (C, count, 2) points evenly spread along each curve and their unit tangents."""
    degree = max(len(c.coeffs) for c in curves) - 1
    coeffs = np.zeros((len(curves), degree + 1))
    for row, c in zip(coeffs, curves):
        row[degree + 1 - len(c.coeffs):] = c.coeffs
    lo, hi = np.array([c.s_range for c in curves]).T
    s = lo[:, None] + (hi - lo)[:, None] * unit_steps(count)[None, :]
    powers = s[:, :, None] ** _powers(degree)[None, None, :]
    d = np.einsum('ckp,cp->ck', powers, coeffs)
    dcoef = coeffs[:, :-1] * _falling(degree)[None, :]
    slope = np.einsum('ckp,cp->ck', powers[:, :, 1:], dcoef) if degree > 0 else np.zeros_like(s)
    t = np.array([c.tangent for c in curves])[:, None, :]
    n = np.concatenate((-t[..., 1:], t[..., :1]), axis=2)
    origin = np.array([c.origin for c in curves])[:, None, :]
    pts = origin + s[..., None] * t + d[..., None] * n
    tan = t + slope[..., None] * n
    return pts, tan / _norms(tan)
