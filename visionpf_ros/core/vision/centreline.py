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
The features of a tape's centre line: (rho, theta, kappa) at the reference point and its ends.

Input: the ordered centre points [m] of the floor frame of the features camera (see
``floor_view``: gamma = 1 / its height, a floor point (x, y) is the image-plane point
gamma (x, y)). The reference point is the point of the centre line nearest that frame's
origin (the optical axis of the features camera), extrapolated along the fitted curve when
it is out of view (a forward camera: the robot's centre). docs/line_detector.md, "Features".

1. the ``window_m`` of arc length of the tape centred on its point nearest the origin
   (shifted to lie within the tape: a forward camera's window starts at the near edge). A
   reference point behind the tape's first point (``near``) is reached along the circle of the
   tape's near part (NEAR_WINDOW_PER_GAP times the gap) when the window's one circle misses
   the points by more than NEAR_CONSISTENCY times the near circle's RMS residual: on a bend's
   entry or exit, or an S-bend, the whole window's circle tilts the tangent;
2. a circle in tangent form (rho, theta, kappa) [m, rad, 1/m]: tangent to the line (rho,
   theta) at its foot rho n(theta), which is then the circle's point nearest the origin, so
   the parameters are the features (docs/curved_paths.md). Exact signed distance, stable
   for kappa -> 0: d = 2 f / (1 + sqrt(1 - 2 kappa f)), f = w - kappa (u^2 + w^2) / 2 with
   u = t . p, w = n . p - rho. Start: the chord's line; Gauss-Newton. A span shorter than
   ``MIN_BEND_SPAN_WIDTHS`` tape widths cannot show a bend: kappa = 0, with the variance of
   half a turn over the span; a bend is kept where it cuts the squared residual by
   BEND_SIGNIFICANCE times a view pixel squared (BEND_SIGNIFICANCE_BEHIND for a reference
   point behind the tape: a refused bend is carried straight over the gap). A centre point
   off the fit (its deletion residual beyond OUTLIER_K robust sigmas: a centre not
   re-measured between the tape's edges keeps the finder's low-order curve) is left out and
   the circle fitted again; first those off the circle of the best OUTLIER_TRIM share of the
   points (least trimmed squares);
3. curvature bounded by what the span can show: at most pi / span (half a turn in view) and
   1 / tape width (tighter, the tape folds on itself);
4. covariance: residual variance (at least one view pixel squared) times the number of
   points per tape width (neighbours share their pixels) times (J^T J)^-1 (a circle's, in
   tangent form at the reference point, carries its bend there); for a reference point a gap
   g behind the tape, plus, for a straight line, the bend its points can show (not half a
   turn, also on a span too short to resolve it) carried from their centroid, a
   curvature change over the unseen gap (UNSEEN_CURVATURE_CHANGE) and the other model's
   spread by its Akaike weight (the near part's circle against the window's; the curvature
   changing in view: two arcs joined at the best centre point, never chosen itself);
5. the visible length ahead of the reference point and, when the tape ends in view, the arc
   length from the reference point to its end (else +inf).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


# a bend needs at least this many tape widths of span to be resolved (else a straight fit)
MIN_BEND_SPAN_WIDTHS = 4.0
# fewer points in the window: the nearest this many along the tape (a circle needs 3, and some
# redundancy against a sample's error)
MIN_WINDOW_POINTS = 5
# how precisely a centre point is known across the tape [view px]: a bend must cut the squared
# residual by BEND_SIGNIFICANCE such variances (3 sigma) to be kept
LATERAL_PRECISION_PX = 1.0
BEND_SIGNIFICANCE = 9.0
# a reference point behind the tape's first point: a refused bend is carried straight over the
# gap, off by (kappa gap) in its tangent, more than the bend's own error (sigma_kappa gap) once
# the bend cuts the squared residual by one variance (z^2 > 1: both scale with gap^2)
BEND_SIGNIFICANCE_BEHIND = 1.0
# a reference point behind the tape's first point (a forward camera: base_link is out of view)
# is reached along the circle of the tape's near part: a window of NEAR_WINDOW_PER_GAP times
# that gap (at least NEAR_WINDOW_MIN_WIDTHS tape widths, at most the configured window), where
# the tape is seen best; the whole window's circle would tilt the tangent on a bend's entry
NEAR_WINDOW_PER_GAP = 1.5
NEAR_WINDOW_MIN_WIDTHS = 2.0 * MIN_BEND_SPAN_WIDTHS
# the near part's circle is used when the longer window's circle misses the points by more
# than this factor of the near one's RMS residual (the curvature changes along the tape)
NEAR_CONSISTENCY = 2.0
NEAR_RESIDUAL_FLOOR_PX = 0.25   # [view px] a centre re-measured between its edges is this good
# a centre point not re-measured between the tape's edges (its profile off the view, across a
# crossing, too faint) keeps the finder's low-order curve, off by up to a fifth of a width on a
# bend; one or two such points on a forward camera's near part tilt the tangent carried back
# to the reference point by degrees: the worst point, when its deletion residual is beyond
# OUTLIER_K robust sigmas (at least OUTLIER_FLOOR_PX view pixels, OUTLIER_FLOOR_WIDTHS tape
# widths), is left out and the circle fitted again, at most OUTLIER_PASSES times
OUTLIER_K = 2.5
OUTLIER_FLOOR_PX = 0.5
OUTLIER_FLOOR_WIDTHS = 0.02
OUTLIER_PASSES = 6
# several such points bend one least-squares circle to them: a window of at least
# OUTLIER_TRIM_MIN_POINTS points first leaves out those off the circle fitted to the
# OUTLIER_TRIM share of them it explains best (least trimmed squares)
OUTLIER_TRIM = 0.7
OUTLIER_TRIM_MIN_POINTS = 8
# a reference point behind the tape: the other model of the covariance, the curvature changing
# in view (a bend's entry or exit, an S-bend's inflection): a near arc joined tangentially to
# the far one at the best of the centre points, with at least JOIN_MIN_NEAR points and
# JOIN_NEAR_WIDTHS tape widths before the join (a near arc that can show a bend) and three
# after it
JOIN_MIN_NEAR = 3
JOIN_NEAR_WIDTHS = 4.0
JOIN_SCREEN_STEPS = 3   # Gauss-Newton steps every join takes before the best goes on alone
# a reference point a gap behind the tape: the tape's curvature may change over the unseen
# gap, by this much (one sigma, a 4 m radius) at a point uniform over it [1/m]; the covariance
# carries it (chosen on the node bench: its forward camera's curved hits' 95 % ellipse then
# holds 91-95 %, 88-91 % without)
UNSEEN_CURVATURE_CHANGE = 0.25
NEWTON_STEPS = 8  # Gauss-Newton iterations (converges in 3-4 from the chord)
JACOBIAN_STEP = 1e-7  # finite-difference step of the parameters [m, rad, 1/m]


@dataclass(frozen=True)
class CurveFeatures:
    """The centre line at the reference point, image-plane units of the features camera."""

    rho: float
    theta: float                    # direction of travel [rad], wrapped
    kappa: float                    # image-plane curvature (floor curvature / gamma)
    covariance: np.ndarray          # of (rho, theta, kappa), 3 x 3
    visible_length_m: float         # arc length of the tape in view ahead of the reference
    end_distance_m: float           # arc length from the reference to a visible end, or inf
    reference_m: tuple[float, float]  # the reference point on the floor [m]
    rms_m: float = 0.0              # the fit's RMS residual on the floor [m]


def _arc_lengths(points: np.ndarray) -> np.ndarray:
    steps = np.hypot(*np.diff(points, axis=0).T)
    return np.concatenate(([0.0], np.cumsum(steps)))


def circle_distances(points: np.ndarray, rho, theta, kappa) -> np.ndarray:
    """
    Return the signed distances (positive: left) of points to the circle (rho, theta, kappa).

    Parameters may be (K, 1) arrays: K circles at once, a (K, N) result.
    """
    s, c = np.sin(theta), np.cos(theta)
    u = c * points[:, 0] + s * points[:, 1]
    w = -s * points[:, 0] + c * points[:, 1] - rho
    f = w - 0.5 * kappa * (u * u + w * w)
    return 2.0 * f / (1.0 + np.sqrt(np.maximum(1.0 - 2.0 * kappa * f, 0.0)))


def _tangent_distances(x: np.ndarray, y: np.ndarray, x0, y0, phi, kappa) -> np.ndarray:
    """Return the signed distances of points (x, y) to the circle through (x0, y0), heading phi."""
    s, c = np.sin(phi), np.cos(phi)
    u = c * (x - x0) + s * (y - y0)
    w = -s * (x - x0) + c * (y - y0)
    f = w - 0.5 * kappa * (u * u + w * w)
    return 2.0 * f / (1.0 + np.sqrt(np.maximum(1.0 - 2.0 * kappa * f, 0.0)))


def _joined_distances(points: np.ndarray, joins: np.ndarray, params: np.ndarray) -> np.ndarray:
    """
    Return the signed distances of points to two arcs joined tangentially, for several joins.

    ``params`` (J, P, 4): the near arc (rho, theta, kappa) in tangent form and the far arc's
    curvature; ``joins`` (J,): the index of each join's first far point, whose foot on the near
    arc is the join. Result (J, P, N).
    """
    rho, theta, near, far = (params[..., i:i + 1] for i in range(4))
    d_near = circle_distances(points, rho, theta, near)
    s, c = np.sin(theta), np.cos(theta)
    q = points[joins][:, None, None, :]
    u = c * q[..., 0] + s * q[..., 1]         # along the near arc's tangent from its foot
    w = -s * q[..., 0] + c * q[..., 1] - rho
    k = np.where(np.abs(near) < 1e-12, 1e-12, near)
    sigma = np.arctan2(k * u, 1.0 - k * w) / k   # the join's arc length from the foot
    turn = near * sigma
    along = sigma * np.sinc(turn / math.pi)
    across = 0.5 * sigma * turn * np.sinc(turn / (2.0 * math.pi)) ** 2
    x0 = -s * rho + c * along - s * across
    y0 = c * rho + s * along + c * across
    d_far = _tangent_distances(points[:, 0], points[:, 1], x0, y0, theta + turn, far)
    beyond = np.arange(len(points)) >= joins[:, None, None]
    return np.where(beyond, d_far, d_near)


def _fit_joined(points: np.ndarray, joins: np.ndarray, start: np.ndarray,
                kappa_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the best join's parameters, residuals and Jacobian (Gauss-Newton).

    Every join takes JOIN_SCREEN_STEPS steps at once; the one that explains the points best
    goes on to convergence.
    """
    params = np.repeat(start[None, :], len(joins), axis=0)
    probes = np.vstack((np.zeros(4), JACOBIAN_STEP * np.eye(4)))
    for i in range(NEWTON_STEPS):
        d = _joined_distances(points, joins, params[:, None, :] + probes[None])
        if i == JOIN_SCREEN_STEPS:   # the best join goes on alone
            best = int(np.argmin(np.sum(d[:, 0] ** 2, axis=1)))
            joins, params, d = joins[best:best + 1], params[best:best + 1], d[best:best + 1]
        jac = (d[:, 1:] - d[:, :1]) / JACOBIAN_STEP                     # (J, 4, N)
        normal = jac @ jac.transpose(0, 2, 1)
        ridge = 1e-12 * np.trace(normal, axis1=1, axis2=2)[:, None, None] * np.eye(4)
        step = np.linalg.solve(normal + ridge, -(jac @ d[:, 0, :, None]))[..., 0]
        params += step
        params[:, 2:] = np.clip(params[:, 2:], -kappa_max, kappa_max)
        if i >= JOIN_SCREEN_STEPS and np.max(np.abs(step)) < 1e-9:
            break
    d = _joined_distances(points, joins, params[:, None, :] + probes[None])
    best = int(np.argmin(np.sum(d[:, 0] ** 2, axis=1)))
    return params[best], d[best, 0], ((d[best, 1:] - d[best, :1]) / JACOBIAN_STEP).T


def _near_window(points_m: np.ndarray, width_m: float) -> float:
    """
    Return the fit window [m] for a reference point behind the tape's first point, else inf.

    NEAR_WINDOW_PER_GAP times the gap, at least NEAR_WINDOW_MIN_WIDTHS tape widths.
    """
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 2:
        return math.inf
    s = _arc_lengths(pts)
    gap = _gap_behind(pts, s, int(np.argmin(np.hypot(pts[:, 0], pts[:, 1]))), width_m)
    if gap <= 0.0:
        return math.inf
    return max(NEAR_WINDOW_PER_GAP * gap, NEAR_WINDOW_MIN_WIDTHS * width_m)


def _gap_behind(points: np.ndarray, s: np.ndarray, near: int, width_m: float) -> float:
    """Return how far [m] the origin's foot lies before the first point (0: within the tape)."""
    if s[near] > width_m:
        return 0.0
    ahead = int(np.searchsorted(s, min(s[-1], NEAR_WINDOW_MIN_WIDTHS * width_m)))
    chord = points[min(max(ahead, 1), len(points) - 1)] - points[0]
    length = math.hypot(*chord)
    return max(float(points[0] @ chord) / length, 0.0) if length > 0.0 else 0.0


def _fit_circle(points: np.ndarray, start: np.ndarray, free: int,
                kappa_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton on the first ``free`` of (rho, theta, kappa); the Jacobian at the end."""
    params = start.astype(float).copy()
    probes = np.vstack((np.zeros(3), JACOBIAN_STEP * np.eye(3)[:free]))  # (free + 1, 3)
    for _ in range(NEWTON_STEPS):
        p = params + probes
        d = circle_distances(points, p[:, :1], p[:, 1:2], p[:, 2:])
        jac = ((d[1:] - d[0]) / JACOBIAN_STEP).T                        # (N, free)
        normal = jac.T @ jac
        step = np.linalg.solve(normal + 1e-12 * np.trace(normal) * np.eye(free), -jac.T @ d[0])
        params[:free] += step
        params[2] = max(-kappa_max, min(kappa_max, params[2]))
        if np.max(np.abs(step)) < 1e-9:
            break
    return params, jac


def centreline_features(points_m: np.ndarray, gamma: float, width_m: float,
                        ends_in_view: bool, window_m: float, metres_per_px: float,
                        bend: bool = True, end_beyond_m: float = 0.0,
                        near: bool = False) -> CurveFeatures | None:
    """
    Fit the centre line (ordered along travel) and return its features, None if degenerate.

    ``bend`` False: a straight line (kappa 0, the variance of half a turn over the span).
    ``end_beyond_m``: the tape goes on this far past its last point (negative: stops short of
    it), as a refined end measured in the image says. ``near``: a reference point behind the
    tape's first point is reached along the circle of the tape's near part (``_near_window``)
    when the window's circle misses the points by more than ``NEAR_CONSISTENCY`` times the
    near one's RMS residual (the curvature changes along the tape: a bend's entry or exit).
    """
    args = (gamma, width_m, ends_in_view)
    whole = _window_features(points_m, *args, window_m, metres_per_px, bend, end_beyond_m,
                             near)
    window = _near_window(points_m, width_m) if near and whole is not None else math.inf
    if window >= window_m:
        return whole and whole.features
    close = _window_features(points_m, *args, window, metres_per_px, bend, end_beyond_m)
    if close is None:
        return whole.features
    chosen, other = whole, close
    if whole.features.rms_m > NEAR_CONSISTENCY * max(
            close.features.rms_m, NEAR_RESIDUAL_FLOOR_PX * metres_per_px):
        chosen, other = close, whole
    # the other extrapolation, weighted by how well it explains the near part of the tape
    near_points = close.points
    ssr = [float(np.sum(circle_distances(near_points, f.rho / gamma, f.theta,
                                         f.kappa * gamma) ** 2))
           for f in (chosen.features, other.features)]
    return _spread(chosen.features, other.features, ssr[1] - ssr[0], close.sigma2, 0)


class _Fit(NamedTuple):
    features: CurveFeatures
    points: np.ndarray     # the centre points fitted [m]
    sigma2: float          # their variance per point, neighbours' shared pixels counted [m^2]


def _spread(chosen: CurveFeatures, other: CurveFeatures, excess: float, sigma2: float,
            extra: int) -> CurveFeatures:
    """
    Return the chosen features with the other extrapolation's spread added to the covariance.

    The two are weighted as models (Akaike): the other one's relative weight is
    exp(-excess / (2 sigma2) - extra), ``excess`` its squared residual beyond the chosen one's
    on the same points, ``extra`` its parameters beyond the chosen one's; the mixture's
    covariance about the chosen features adds that weight times their difference squared.
    """
    ratio = math.exp(-max(0.5 * excess / max(sigma2, 1e-300) + extra, 0.0))  # at most 1
    weight = ratio / (1.0 + ratio)
    d = np.array([other.rho - chosen.rho, math.remainder(other.theta - chosen.theta, 2 * math.pi),
                  other.kappa - chosen.kappa])
    return dataclasses.replace(chosen, covariance=chosen.covariance + weight * np.outer(d, d))


def _unseen_change(gap: float) -> np.ndarray:
    """
    Return the (rho, theta) covariance [m, rad] of a curvature change over an unseen gap.

    The curvature changes by UNSEEN_CURVATURE_CHANGE (one sigma) at a point uniform over the
    gap: carried a length l of it, the tangent is off by -change l, the offset by change l^2 / 2
    (docs/line_detector.md, "Features").
    """
    change2 = UNSEEN_CURVATURE_CHANGE ** 2
    return change2 * np.array([[gap ** 4 / 20.0, -gap ** 3 / 8.0],
                               [-gap ** 3 / 8.0, gap ** 2 / 3.0]])


def _lever(points: np.ndarray, theta: float, ref: np.ndarray) -> float:
    """Return the distance [m] along the direction theta from ``ref`` to the points' centroid."""
    return abs(float((points.mean(axis=0) - ref) @ np.array([math.cos(theta), math.sin(theta)])))


def _carried(lever: float) -> np.ndarray:
    """
    Return the (rho, theta) covariance [m, rad] per unit curvature variance over ``lever``.

    A bend kappa the straight line does not fit, carried back a length l from where the line
    is its tangent, puts the tangent off by -kappa l and the offset by kappa l^2 / 2.
    """
    v = np.array([0.5 * lever ** 2, -lever])
    return np.outer(v, v)


def _fit_window(local: np.ndarray, start: np.ndarray, free: int, kappa_max: float,
                bend_gain: float, measured: float = 0.0
                ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """
    Fit the window's circle; return (free, params, jac, residuals).

    A bend (``free`` 3) is kept only where it cuts the squared residual by ``bend_gain``
    (the centres' precision), else the straight line's; ``measured`` > 0 (that precision
    squared): by ``bend_gain`` times the centres' scattered variance about the bend in units
    of it, when larger.
    """
    params, jac = _fit_circle(local, start, free, kappa_max)
    resid = circle_distances(local, *params)
    if free == 3:  # keep the bend only where it explains more than the centre's precision
        straight, straight_jac = _fit_circle(local, start, 2, kappa_max)
        gain = float(np.sum(circle_distances(local, *straight) ** 2) - resid @ resid)
        if measured > 0.0:   # the centres' scatter about the bend, when beyond their precision
            bend_gain *= max(1.0, float(resid @ resid) / max(1, len(local) - 3) / measured)
        if gain < bend_gain:
            free, params, jac = 2, straight, straight_jac
            resid = circle_distances(local, *params)
    return free, params, jac, resid


def _trimmed_inliers(local: np.ndarray, start: np.ndarray, free: int, kappa_max: float,
                     bend_gain: float, floor: float, resid: np.ndarray,
                     measured: float = 0.0) -> np.ndarray:
    """
    Return which centre points lie within OUTLIER_K robust sigmas of the trimmed circle.

    The trimmed circle is fitted to the OUTLIER_TRIM share of the points it explains best
    (two concentration steps from the least-squares residuals ``resid``), so that several
    points off the tape, to which one least-squares circle bends, stand out; the sigma is its
    residuals' MAD, at least ``floor``.
    """
    share = math.ceil(OUTLIER_TRIM * len(local))
    best = np.sort(np.argsort(np.abs(resid), kind='stable')[:share])
    for _ in range(2):
        kept = _fit_window(local[best], start, free, kappa_max, bend_gain, measured)
        distances = circle_distances(local, *kept[1])
        best = np.sort(np.argsort(np.abs(distances), kind='stable')[:len(best)])
    sigma = max(1.4826 * float(np.median(np.abs(kept[3]))), floor)
    return np.abs(distances) <= OUTLIER_K * sigma


def _deletion_residuals(resid: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """Return each point's distance from the fit of the others: |residual| / (1 - leverage)."""
    leverage = np.einsum('ij,jk,ik->i', jac, np.linalg.pinv(jac.T @ jac), jac)
    return np.abs(resid) / np.maximum(1.0 - leverage, 1e-3)


def _outlier(resid: np.ndarray, jac: np.ndarray, floor: float) -> int:
    """
    Return the centre point the fit explains worst when it is an outlier, else -1.

    Its deletion residual (its distance from the fit of the others, as a circle bends to a
    point at the window's end) beyond OUTLIER_K robust sigmas of them all, the sigma at least
    ``floor`` (OUTLIER_FLOOR_PX view pixels, OUTLIER_FLOOR_WIDTHS tape widths: a centre
    re-measured between the tape's edges).
    """
    deleted = _deletion_residuals(resid, jac)
    sigma = max(1.4826 * float(np.median(deleted)), floor)
    worst = int(np.argmax(deleted))
    return worst if deleted[worst] > OUTLIER_K * sigma else -1


def _joined(local: np.ndarray, params: np.ndarray, kappa_max: float,
            width_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """
    Return the (params, jac, residuals) of the best two joined arcs through the points, or None.

    Every join with at least JOIN_MIN_NEAR points and JOIN_NEAR_WIDTHS tape widths before it
    (a near arc that can show a bend) and three points after it is fitted, from one circle's
    ``params``; the best explains the points best.
    """
    s = _arc_lengths(local)
    joins = np.arange(JOIN_MIN_NEAR, len(local) - 2)
    joins = joins[s[joins] >= JOIN_NEAR_WIDTHS * width_m]
    if not len(joins):
        return None
    fit, resid, jac = _fit_joined(local, joins, np.append(params, params[2]), kappa_max)
    return fit, jac, resid


def _window_features(points_m: np.ndarray, gamma: float, width_m: float, ends_in_view: bool,
                     window_m: float, metres_per_px: float, bend: bool,
                     end_beyond_m: float, join: bool = False) -> _Fit | None:
    """Fit the circle of the window and return its features (centreline_features' steps)."""
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 2:
        return None
    s = _arc_lengths(pts)
    if s[-1] <= 0.0:
        return None
    near = int(np.argmin(np.hypot(pts[:, 0], pts[:, 1])))
    gap = _gap_behind(pts, s, near, width_m)
    # the window_m of tape centred on the nearest point, shifted to lie within the tape
    lo = min(max(s[near] - 0.5 * window_m, 0.0), max(s[-1] - window_m, 0.0))
    sel = (s >= lo) & (s <= lo + window_m)
    if np.count_nonzero(sel) < MIN_WINDOW_POINTS:  # sparse samples: the nearest few
        order = np.argsort(np.abs(s - s[near]), kind="stable")[:MIN_WINDOW_POINTS]
        sel = np.zeros(len(pts), bool)
        sel[order] = True
    local = window = pts[sel]
    chord = local[-1] - local[0]
    if math.hypot(*chord) <= 0.0:
        return None
    t = chord / math.hypot(*chord)
    theta0 = math.atan2(t[1], t[0])
    centre = local.mean(axis=0)
    span = float(np.ptp(local @ t))
    free = free_max = 3 if bend and span >= MIN_BEND_SPAN_WIDTHS * width_m and len(local) >= 4 \
        else 2
    kappa_max = min(1.0 / width_m, math.pi / max(span, width_m))
    start = np.array([-math.sin(theta0) * centre[0] + math.cos(theta0) * centre[1], theta0, 0.0])
    spacing = span / max(1, len(local) - 1)
    per_width = max(1.0, width_m / spacing) if spacing > 0 else 1.0
    floor2 = (LATERAL_PRECISION_PX * metres_per_px) ** 2
    significance = BEND_SIGNIFICANCE_BEHIND if gap > 0.0 else BEND_SIGNIFICANCE
    bend_gain = significance * floor2 * per_width
    measured = floor2 if gap > 0.0 else 0.0   # the z^2 test against the centres' own scatter
    free, params, jac, resid = _fit_window(local, start, free, kappa_max, bend_gain, measured)
    floor = max(OUTLIER_FLOOR_PX * metres_per_px, OUTLIER_FLOOR_WIDTHS * width_m)
    # every point within OUTLIER_K floor sigmas of the fit of the others: none is an outlier
    if np.max(_deletion_residuals(resid, jac)) > OUTLIER_K * floor:
        if len(local) >= OUTLIER_TRIM_MIN_POINTS:   # several such centres: the trimmed fit's
            good = _trimmed_inliers(local, start, free_max, kappa_max, bend_gain, floor, resid,
                                    measured)
            if not good.all() and np.count_nonzero(good) >= MIN_WINDOW_POINTS:
                local = local[good]
                free, params, jac, resid = _fit_window(local, start, free_max, kappa_max,
                                                       bend_gain, measured)
        for _ in range(OUTLIER_PASSES):   # a centre off the circle: left out, fitted again
            worst = _outlier(resid, jac, floor)
            if worst < 0 or len(local) <= MIN_WINDOW_POINTS:
                break
            local = np.delete(local, worst, axis=0)
            free, params, jac, resid = _fit_window(local, start, free_max, kappa_max,
                                                   bend_gain, measured)

    def fitted(local, free, params, jac, resid) -> tuple[CurveFeatures, float]:
        dof = max(1, len(local) - free)
        sigma2 = max(float(resid @ resid) / dof, floor2) * per_width
        cov = np.zeros((3, 3))
        shown = min(free, 3)   # a join's far curvature is no feature: marginalised
        cov[:shown, :shown] = (sigma2 * np.linalg.pinv(jac.T @ jac))[:shown, :shown]
        rho, theta, kappa = params[:3]
        n = np.array([-math.sin(theta), math.cos(theta)])
        ref = rho * n
        if free < 3:  # a bend the span cannot show: kappa 0 +- half a turn over the span
            cov[2, 2] = (0.5 * math.pi / max(span, width_m)) ** 2
            if gap > 0.0 and len(local) >= 4:
                # carried over a gap: the bend these points can show, refused, not fitted or
                # too short to be resolved (its sigma grows as the span shrinks)
                bent, bent_jac = _fit_circle(local, start, 3, kappa_max)
                r = circle_distances(local, *bent)
                s2 = max(float(r @ r) / max(1, len(local) - 3), floor2) * per_width
                cov[2, 2] = min(cov[2, 2], s2 * float(np.linalg.pinv(bent_jac.T @ bent_jac)[2, 2])
                                + bent[2] ** 2)
        if gap > 0.0:
            if free < 3:   # a line is a bend's tangent at its points' centroid: carried from there
                cov[:2, :2] += cov[2, 2] * _carried(_lever(local, theta, ref))
            # (a circle's own covariance, in tangent form at the reference, carries its bend)
            cov[:2, :2] += _unseen_change(gap)   # the curvature may change over the unseen gap
        s_ref = s[near] + float((ref - pts[near]) @ t)
        last = s[-1] + end_beyond_m
        visible = max(float(last - max(s_ref, 0.0)), 0.0)
        end = float(max(last - s_ref, 0.0)) if ends_in_view else math.inf
        scale = np.diag([gamma, 1.0, 1.0 / gamma])  # floor -> image plane of the features camera
        return CurveFeatures(gamma * rho, math.remainder(theta, 2 * math.pi), kappa / gamma,
                             scale @ cov @ scale, visible, end, (float(ref[0]), float(ref[1])),
                             math.sqrt(float(resid @ resid) / len(local))), sigma2

    one, sigma2 = fitted(local, free, params, jac, resid)
    if not (join and gap > 0.0 and free_max == 3):
        return _Fit(one, local, sigma2)
    # the other model: the curvature changes in view, the near arc joined to the far one; on
    # every centre of the window (one circle's outliers may be the near arc, or centres cut by
    # the view's edge: both look alike, so it widens the covariance and is not chosen)
    joined = _joined(window, params, kappa_max, width_m)
    if joined is None:
        return _Fit(one, local, sigma2)
    fit, jac2, resid2 = joined
    two, _ = fitted(window, 4, fit, jac2, resid2)
    excess = float(resid2 @ resid2) - float(np.sum(circle_distances(window, *params) ** 2))
    return _Fit(_spread(one, two, excess, sigma2, 5 - free), local, sigma2)
