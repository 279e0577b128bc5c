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
Stage 7 and the entry point: candidates to a tape, and the tracker.

``find_tape`` searches the prior's channel, polarity and scales first and stops there when it
is sure; otherwise it searches every channel, both polarities and every scale and keeps the
best candidate, so a prior orders the search and never gates it. While tracking it looks in a
region around the last centreline, at scales around the learned width, with the tracked
channel and polarity; when that fails the whole view is searched again (re-acquisition).
"""

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from .curve import Centreline, fit_centreline, line_fits, polyval, sample_many
from .evidence import (confidence, evidence, FEATURES, floor_structure, load_model, profiles,
                       turning, with_chord)
from .ends import chord_to_end, cut_ends
from .ridges import (channel_image, channel_order, DARK, LIGHT, level_count, level_sigma,
                     median_rows, merge_collinear, nearest_pixels, point_components, Pyramid,
                     Ridge, ridge_point_sets, ridge_response)
from .view import FloorView, TapeCurve, TapePrior, Track, TUNING, Tuning

POLARITY_SIGN = {'dark': DARK, 'light': LIGHT}
SIGN_POLARITY = {DARK: 'dark', LIGHT: 'light'}


@lru_cache(maxsize=4)
def _model(name: str):
    return load_model(Path(__file__).with_name(name))


@dataclass(frozen=True)
class _Scored:
    curve: Centreline
    width_px: float
    sign: int
    channel: str
    confidence: float
    features: np.ndarray
    rejected: str
    level: int = 0
    index: int = 0        # into _Search.lines
    points: np.ndarray | None = None   # the ridge's points on the floor view
    bent: bool = False    # ranked by its curve (a bent ridge), not by its chord


class _Search:
    """One frame's search: pyramids and responses are computed once, on demand."""

    def __init__(self, image: np.ndarray, valid: np.ndarray, tuning: Tuning,
                 expected_px: float = 0.0, reference_px: np.ndarray | None = None,
                 max_width_px: float = math.inf) -> None:
        self.image, self.valid, self.tuning = image, valid, tuning
        # the width the prior or the track expects and the features' reference point, in
        # this image's pixels: evidence (0 and None: not known)
        self.expected_px, self.reference_px = expected_px, reference_px
        self.max_width_px = max_width_px   # the widest tape in this view (inf: scale unknown)
        self.pyramids: dict[str, Pyramid] = {}
        self.responses: dict[tuple[str, int], object] = {}
        self.scored: list[_Scored] = []
        self.lines: list[tuple] = []      # every candidate's line, for the rejectors

    def levels(self, channel: str) -> Pyramid:
        if channel not in self.pyramids:
            self.pyramids[channel] = Pyramid(channel_image(self.image, channel))
        return self.pyramids[channel]

    def response(self, channel: str, level: int):
        key = (channel, level)
        if key not in self.responses:
            self.responses[key] = ridge_response(self.levels(channel)[level], level,
                                                 self.tuning.sigma_px)
        return self.responses[key]

    def level_widths(self) -> np.ndarray:
        """Return the tape width [px] each pyramid level's scale is tuned to."""
        n = level_count(self.image.shape[:2], self.tuning.min_level_side_px)
        return np.array([2.0 * level_sigma(lv, self.tuning.sigma_px) * 2 ** lv
                         for lv in range(n)])

    def run(self, channel: str, levels, signs) -> None:
        """Score the candidates of one channel, some levels and polarities; keep them."""
        t = self.tuning
        found = []
        for level in levels:
            resp = self.response(channel, level)
            points = ridge_point_sets(resp, tuple(signs), t.ridge_noise_k,
                                      t.ridge_min_response)
            for sign in signs:
                found += point_components(*points[sign], resp, sign, channel, t.min_ridge_px,
                                          t.candidates_per_scale)
        # one pass for every level and polarity: pieces join only within theirs
        ridges = merge_collinear(found, t.merge_angle_deg, t.merge_offset_widths)
        if ridges:
            self.scored += self._score(ridges, channel)

    def _measure(self, ridges, curves, widths, channel, features: bool = True):
        """
        Return the candidates' evidence, stations and normals.

        ``features`` False: only the evidence's refined widths, centre offsets and stations
        with both edges (from the profiles alone), its features NaN.
        """
        t = self.tuning
        centres, tangents = sample_many(curves, t.stations)
        normals = np.dstack((-tangents[..., 1], tangents[..., 0]))
        # each profile is read at the coarsest level where the tape is still a few samples wide
        level_of = np.clip(np.floor(np.log2(np.maximum(widths, 1e-6) / t.profile_min_width_px)),
                           0, level_count(self.image.shape[:2], t.min_level_side_px) - 1)
        prof = profiles(self.levels(channel), level_of.astype(int), centres, normals, widths, t)
        if not features:      # the view's chords, the ends and the curve's turn are not read
            none = np.zeros(len(curves))
            return evidence(prof, np.array([r.sign for r in ridges]), widths, none, none, none,
                            none, t, features=False), centres, normals
        residual = np.array([c.residual for c in curves])
        length = np.linalg.norm(np.diff(centres, axis=1), axis=2).sum(axis=1)
        # how far the view goes on beyond the nearer end: a tape comes into view at its edge
        chord, both = _chords_gaps(self.valid, centres.mean(axis=1), tangents.mean(axis=1),
                                   np.concatenate((centres[:, 0], centres[:, -1])),
                                   np.concatenate((-tangents[:, 0], tangents[:, -1])))
        gap = np.minimum(both[:len(centres)], both[len(centres):])
        signs = np.array([r.sign for r in ridges])
        beyond = None
        if self.reference_px is not None:   # how far along each chord the reference lies outside
            along = np.einsum('ij,ij->i', self.reference_px - np.array([c.origin for c in curves]),
                              np.array([c.tangent for c in curves]))
            s_range = np.array([c.s_range for c in curves])
            beyond = np.maximum(np.maximum(s_range[:, 0] - along, along - s_range[:, 1]), 0.0)
        wiggle = turning(tangents)
        ev = evidence(prof, signs, widths, residual, length, chord, gap, t, self.expected_px,
                      beyond, wiggle)
        if t.chord_to_end:   # a tape that ends in view covers the chord up to its end
            cut = cut_ends(self.levels(channel), level_of.astype(int), centres, tangents,
                           widths, signs, ev.contrast, self.valid, t, length)
            if cut.any():
                gaps = np.column_stack((both[:len(centres)], both[len(centres):]))
                edge = t.end_edge_widths * widths + _reach_samples(*self.valid.shape)[1][1]
                # the profiles' measures stay: only the chord's features are measured again
                ev = with_chord(ev, length, chord_to_end(chord, length, gaps, cut, edge,
                                                         t.end_min_chord_share), gap, t)
        return ev, centres, normals

    def _score(self, ridges, channel) -> list[_Scored]:
        t = self.tuning
        model = _model(t.confidence_file)
        if t.reject_off_view:   # the tape lies on the floor the view sees
            ridges = [r for r in _on_floor_many(ridges, self.valid)
                      if len(r.points) >= max(t.min_ridge_px, 2)]
            if not ridges:
                return []
        curves = line_fits([r.points for r in ridges], [r.weights for r in ridges])
        fitted = set()
        # (only where there is a choice: more ridges than the few refined)
        bent = _bent(ridges, curves, t, self.valid, self.reference_px) \
            if t.rank_bent_by_curve and len(ridges) > t.refined_candidates else ()
        for i in bent:
            # a bent ridge is ranked by its curve, not by its chord; a corner (two straight
            # pieces meeting: grout, a tile's edge) keeps its chord
            curve = _bent_curve(ridges[i], t)
            if curve is not None:
                curves[i] = curve
                fitted.add(i)
        # one candidate (a tracked frame's) is refined whatever its first features say: they
        # are not read, only its width
        ev, centres, normals = self._measure(ridges, curves, np.array([r.width_px
                                                                       for r in ridges]),
                                             channel, features=len(ridges) > 1)
        first = confidence(ev.features, model) if len(ridges) > 1 else np.zeros(1)
        # the most promising few get the robust curve, the centre and width from their edges
        sel = [int(i) for i in np.argsort(first)[::-1][:t.refined_candidates]]
        curves = list(curves)
        widths = ev.width_px.copy()
        for i in sel:
            if i not in fitted:
                r = ridges[i]
                curves[i] = _fit(r.points, r.weights, r.width_px, t)
        # the corrected centres and widths need the profiles only, not the features
        ev1, centres1, normals1 = self._measure([ridges[i] for i in sel],
                                                [curves[i] for i in sel], widths[sel], channel,
                                                features=False)
        ridge_curves = list(curves)
        for j, i in enumerate(sel):
            ok = ev1.valid_stations[j]
            if ok.sum() >= 3:
                moved = (centres1[j] + ev1.offsets[j][:, None] * normals1[j])[ok]
                curves[i] = curves[i].corrected(moved, t.correction_degree)
                widths[i] = ev1.width_px[j]
        if t.verify_correction_ends:
            self._verify_ends(ridges, sel, ridge_curves, curves, widths, ev1, centres1,
                              normals1, channel)
        ev2, centres2, _ = self._measure([ridges[i] for i in sel], [curves[i] for i in sel],
                                         widths[sel], channel)
        features = ev.features.copy()
        features[sel] = ev2.features
        conf = first.copy()
        conf[sel] = confidence(ev2.features, model)
        widths[sel] = ev2.width_px
        contrast = ev.contrast.copy()
        contrast[sel] = ev2.contrast
        mid = centres.mean(axis=1)
        mid[sel] = centres2.mean(axis=1)
        dirs = np.array([c.tangent for c in curves])
        # the tape lies on the floor the camera sees: beyond the view's edge the remap only
        # repeats the border (streaks of perfect, constant-width lines)
        on_view = np.empty(len(ridges))
        rest = np.ones(len(ridges), bool)
        rest[sel] = False
        if rest.any():      # the refined ones' are read on their corrected stations only
            on_view[rest] = _on_view(self.valid, centres[rest])
        on_view[sel] = _on_view(self.valid, centres2)
        off_view = t.reject_off_view & (on_view < t.min_on_view)
        strong = (features[:, FEATURES.index('coverage')] >= t.structure_coverage) & ~off_view
        # the rejectors see every line of every stage so far (a grid seen partly at each level)
        base = len(self.lines)
        self.lines += [(d, m, w, c, r.sign, s) for d, m, w, c, r, s in
                       zip(dirs, mid, widths, contrast, ridges, strong)]
        return [_Scored(curves[i], float(widths[i]), ridges[i].sign, channel, float(conf[i]),
                        features[i], 'off_view' if off_view[i] else '', ridges[i].level,
                        base + i, ridges[i].points, i in fitted) for i in sel]

    def _verify_ends(self, ridges, sel, ridge_curves, curves, widths, ev1, centres1,
                     normals1, channel) -> None:
        """
        Correct the few refined curves again, their ends past the measured stations verified.

        The centre correction is measured at the stations with both edges seen; past the
        first and the last of them its polynomial is extrapolated. That is right where the
        ridge's curve left the tape (its edges then unseen at its stations) and wrong where
        the tape ends under an occluder, in a shadow or past a strip (the ridge goes on along
        the other thing): the corrected curve's profiles there tell which. Each end station
        whose corrected place shows both edges is measured there; one that does not keeps
        the ridge's curve (no correction measured, none made).
        """
        t = self.tuning
        redo = [j for j, i in enumerate(sel) if ev1.valid_stations[j].sum() >= 3
                and not _inner_span(ev1.valid_stations[j]).all()]
        if not redo:
            return
        ev2, centres2, normals2 = self._measure(
            [ridges[sel[j]] for j in redo], [curves[sel[j]] for j in redo],
            widths[[sel[j] for j in redo]], channel, features=False)
        for k, j in enumerate(redo):
            i, ok = sel[j], ev1.valid_stations[j]
            ends = ~_inner_span(ok)
            seen = ends & ev2.valid_stations[k]
            moved = centres1[j] + ev1.offsets[j][:, None] * normals1[j]
            moved[seen] = centres2[k][seen] + ev2.offsets[k][seen, None] * normals2[k][seen]
            moved[ends & ~seen] = centres1[j][ends & ~seen]
            curves[i] = ridge_curves[i].corrected(moved[ok | ends], t.correction_degree)

    def best(self) -> _Scored | None:
        if self.lines:
            d, m, w, c, sign, strong = (np.array(v) for v in zip(*self.lines))
            names = floor_structure(d, m, w, c, sign, strong, self.tuning, self.max_width_px)
            # only those whose rejection changes are copied (the others are kept as they are)
            self.scored = [s if (s.rejected or str(names[s.index])) == s.rejected
                           else replace(s, rejected=str(names[s.index])) for s in self.scored]
        ok = [s for s in self.scored if not s.rejected]
        return max(ok, key=lambda s: s.confidence) if ok else None


def _inner_span(ok: np.ndarray) -> np.ndarray:
    """Return the stations from the first to the last ``ok`` one (the span they measure)."""
    first, last = np.flatnonzero(ok)[[0, -1]]
    span = np.zeros(len(ok), bool)
    span[first:last + 1] = True
    return span


def _fit(points: np.ndarray, weights: np.ndarray, width: float, t: Tuning) -> Centreline:
    """Fit a centreline; points within a fraction of the tape's width of it are on the tape."""
    return fit_centreline(points, weights, t.max_degree, t.degree_gain, t.robust_k,
                          t.robust_iterations, max(t.min_residual_px, t.fit_tolerance_widths
                                                   * width))


def _bent(ridges: list[Ridge], curves: list[Centreline], t: Tuning, valid: np.ndarray,
          reference_px: np.ndarray | None) -> list[int]:
    """
    Return the ridges their line leaves off the tape: long, and bent beyond a share of a width.

    The first look measures every ridge along its line; along a bent tape's chord the
    profiles miss the tape, so its first confidence is near zero and it would not be among
    the few refined. Such a ridge (the strongest few) gets its curve before it is ranked, if
    its end nearer the reference point (the robot, behind a forward camera's view) lies at the
    view's edge: a tape comes into view there; a bent piece that starts inside the view is a
    part of a tape whose near part lies elsewhere (the near part's search looks for it).
    """
    bent = [i for i, (r, c) in enumerate(zip(ridges, curves))
            if c.residual > t.bent_residual_widths * r.width_px
            and c.s_range[1] - c.s_range[0] >= t.bent_min_length_widths * r.width_px]
    if bent and reference_px is not None and t.bent_from_edge:
        h, w = valid.shape
        u, v = np.rint(reference_px).astype(int)
        if not (0 <= u < w and 0 <= v < h and valid[v, u]):     # the reference: off the view
            ends, outward = [], []
            for i in bent:
                s = (ridges[i].points - curves[i].origin) @ curves[i].tangent
                pair = ridges[i].points[[int(np.argmin(s)), int(np.argmax(s))]]
                k = int(np.argmin(np.linalg.norm(pair - reference_px, axis=1)))
                ends.append(pair[k])
                outward.append(curves[i].tangent * (1.0 if k else -1.0))
            gap = _gaps(valid, np.array(ends), np.array(outward))
            bent = [i for i, g in zip(bent, gap)
                    if g <= t.off_edge_widths * ridges[i].width_px]
    strength = [-float(ridges[i].weights.sum()) for i in bent]   # the strongest few
    return [bent[j] for j in np.argsort(strength, kind='stable')[:t.bent_candidates]]


def _bent_curve(ridge: Ridge, t: Tuning) -> Centreline | None:
    """
    Return the curve a bent ridge is ranked by, or None (it keeps its chord).

    Its robust curve if the ridge follows it (:func:`_follows`); else, with
    ``follow_branches``, a ridge holding a branch (a strip or a shadow's edge touching the
    tape: one component) is ranked by the curve of its part that follows its curve
    (:func:`_tape_part`), refitted, if that part follows the new curve within
    ``follow_part_residual_widths``: the tape without its branch follows its curve closely,
    a bend one curve cannot follow leaves a share of the width everywhere.
    """
    curve = _fit(ridge.points, ridge.weights, ridge.width_px, t)
    if _follows(ridge, curve, t):
        return curve
    part = _tape_part(ridge, curve, t) if t.follow_branches else None
    if part is None:
        return None
    curve = _fit(part.points, part.weights, ridge.width_px, t)
    close = replace(t, bent_max_residual_widths=t.follow_part_residual_widths)
    return curve if _follows(part, curve, close) else None


def _follows(ridge: Ridge, curve: Centreline, t: Tuning) -> bool:
    """
    Return whether a bent ridge follows its curve as a tape's does.

    Within a share of its width (a network of grout lines does not), and closer than two
    straight lines split somewhere along the chord (two straight pieces meeting at an angle,
    a tile's corner: the curve rounds the corner).
    """
    w = np.maximum(ridge.weights, 1e-9)
    rel = ridge.points - curve.origin
    s = rel @ curve.tangent
    r = rel @ np.array([-curve.tangent[1], curve.tangent[0]]) - polyval(curve.coeffs, s)
    curve_ms = float((w * r * r).sum() / w.sum())
    if curve_ms > (t.bent_max_residual_widths * ridge.width_px) ** 2:
        return False
    return not (t.reject_corners and
                _two_lines_ms(rel, w, s) * t.corner_gain ** 2 < curve_ms)


def _tape_part(ridge: Ridge, curve: Centreline, t: Tuning) -> Ridge | None:
    """
    Return a ridge's points within ``bent_max_residual_widths`` of its curve, or None.

    None unless they hold ``follow_min_share`` of the ridge's weight: the rest is a branch
    (a strip, a shadow's edge touching the tape), not a network of lines.
    """
    rel = ridge.points - curve.origin
    s = rel @ curve.tangent
    r = rel @ np.array([-curve.tangent[1], curve.tangent[0]]) - polyval(curve.coeffs, s)
    on = np.abs(r) <= t.bent_max_residual_widths * ridge.width_px
    w = np.maximum(ridge.weights, 1e-9)
    if on.sum() < 6 or w[on].sum() < t.follow_min_share * w.sum():
        return None
    return replace(ridge, points=ridge.points[on], weights=ridge.weights[on])


def _two_lines_ms(rel: np.ndarray, w: np.ndarray, s: np.ndarray) -> float:
    """
    Return the least weighted mean square distance of points from two lines fitted apart.

    The points split at every place along s (three points at least on each side); each side's
    line is its principal axis, its mean square distance the smaller eigenvalue of its
    covariance (running sums of the moments: every split at once).
    """
    order = np.argsort(s, kind='stable')
    x, y, w = rel[order, 0], rel[order, 1], w[order]
    moments = np.cumsum(np.column_stack((w, w * x, w * y, w * x * x, w * x * y, w * y * y)),
                        axis=0)
    k = np.arange(3, len(x) - 2)          # the first k points on one side
    if len(k) == 0:
        return np.inf
    left = moments[k - 1]
    right = moments[-1] - left

    def spread(m):   # total weight times the smaller eigenvalue of the covariance
        n = m[:, 0]
        mx, my = m[:, 1] / n, m[:, 2] / n
        cxx, cxy, cyy = m[:, 3] / n - mx * mx, m[:, 4] / n - mx * my, m[:, 5] / n - my * my
        half = 0.5 * (cxx - cyy)
        return n * np.maximum(0.5 * (cxx + cyy) - np.sqrt(half * half + cxy * cxy), 0.0)
    return float((spread(left) + spread(right)).min() / moments[-1, 0])


def _pixels(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the nearest pixel columns and rows of (..., 2) points (NaN: out of any view)."""
    with np.errstate(invalid='ignore'):     # a degenerate curve's NaN becomes a far pixel
        return np.rint(pts[..., 0]).astype(int), np.rint(pts[..., 1]).astype(int)


def _on_floor(ridge: Ridge, valid: np.ndarray) -> Ridge:
    """Return the ridge without its points off the valid view (seen at the view's level)."""
    h, w = valid.shape
    u, v = np.rint(ridge.points[:, 0]).astype(int), np.rint(ridge.points[:, 1]).astype(int)
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    ok[ok] = valid[v[ok], u[ok]]
    return ridge if ok.all() else replace(ridge, points=ridge.points[ok],
                                          weights=ridge.weights[ok])


def _on_floor_many(ridges: list[Ridge], valid: np.ndarray) -> list[Ridge]:
    """Return :func:`_on_floor` of every ridge, all points looked up at once."""
    if len(ridges) < 2:
        return [_on_floor(r, valid) for r in ridges]
    h, w = valid.shape
    pts = np.concatenate([r.points for r in ridges])
    u, v = np.rint(pts[:, 0]).astype(int), np.rint(pts[:, 1]).astype(int)
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    ok[ok] = valid[v[ok], u[ok]]
    ends = np.cumsum([len(r.points) for r in ridges])
    if ok.all():
        return list(ridges)
    out = []
    for r, keep in zip(ridges, np.split(ok, ends[:-1])):
        out.append(r if keep.all() else replace(r, points=r.points[keep],
                                                weights=r.weights[keep]))
    return out


def _on_view(valid: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Return the fraction of each candidate's (C, K, 2) stations on the valid view."""
    h, w = valid.shape
    u, v = nearest_pixels(centres[..., 0]), nearest_pixels(centres[..., 1])
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    return (ok & valid[np.clip(v, 0, h - 1), np.clip(u, 0, w - 1)]).mean(axis=1)


@lru_cache(maxsize=8)
def _reach_samples(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Return :func:`_chords`' and :func:`_gaps`' distances along a line for an h x w view."""
    reach = float(np.hypot(h, w))
    chord, gap = np.linspace(-reach, reach, 129), np.linspace(0.0, reach, 97)
    chord.flags.writeable = gap.flags.writeable = False
    return chord, gap


def _chords_gaps(valid: np.ndarray, origins: np.ndarray, tangents: np.ndarray,
                 ends: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return :func:`_chords` and :func:`_gaps` (the same samples, looked up at once)."""
    h, w = valid.shape
    s_chord, s_gap = _reach_samples(h, w)
    tangents = tangents / np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-9)
    chord_pts = origins[:, None, :] + s_chord[None, :, None] * tangents[:, None, :]
    gap_pts = ends[:, None, :] + s_gap[None, :, None] * directions[:, None, :]
    u, v = _pixels(np.concatenate((chord_pts.reshape(-1, 2), gap_pts.reshape(-1, 2))))
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    # np.clip's values by the ufuncs alone (its wrapper costs more than the work here)
    ok &= valid[np.minimum(np.maximum(v, 0), h - 1), np.minimum(np.maximum(u, 0), w - 1)]
    split = chord_pts.shape[0] * chord_pts.shape[1]
    chord = ok[:split].reshape(chord_pts.shape[:2]).sum(axis=1) * (s_chord[1] - s_chord[0])
    on = ok[split:].reshape(gap_pts.shape[:2])
    first_out = np.where(on.all(axis=1), len(s_gap) - 1, np.argmin(on, axis=1))
    return chord, s_gap[first_out]


def _gaps(valid: np.ndarray, ends: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Return how far the valid view goes on from each end point along its direction [px]."""
    h, w = valid.shape
    s = np.linspace(0.0, float(np.hypot(h, w)), 97)
    pts = ends[:, None, :] + s[None, :, None] * directions[:, None, :]
    u, v = _pixels(pts)
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    ok &= valid[np.clip(v, 0, h - 1), np.clip(u, 0, w - 1)]
    first_out = np.where(ok.all(axis=1), len(s) - 1, np.argmin(ok, axis=1))
    return s[first_out]


def _chords(valid: np.ndarray, origins: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """Return the length of each line's chord through the valid part of the view [px]."""
    h, w = valid.shape
    reach = float(np.hypot(h, w))
    s = np.linspace(-reach, reach, 129)
    tangents = tangents / np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-9)
    pts = origins[:, None, :] + s[None, :, None] * tangents[:, None, :]
    u, v = _pixels(pts)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    ok = inside & valid[np.clip(v, 0, h - 1), np.clip(u, 0, w - 1)]
    return ok.sum(axis=1) * (s[1] - s[0])


def _levels_for(widths: np.ndarray, lo: float, hi: float) -> list[int]:
    return [lv for lv, w in enumerate(widths) if lo / np.sqrt(2) <= w <= hi * np.sqrt(2)]


def _result(best: _Scored, view: FloorView, offset, forward_hint: float, tuning: Tuning,
            track: Track | None, stations: int = 0):
    pts, tan = best.curve.sample(max(tuning.stations, stations, 2))
    pts = pts + offset
    forward = np.array([-np.sin(forward_hint), -np.cos(forward_hint)])   # (u, v) of travel
    if (pts[-1] - pts[0]) @ forward < 0:
        pts, tan = pts[::-1], -tan[::-1]
    h, w = view.valid.shape
    # a ridge fades within a few pixels of its level before the view's edge
    margin = tuning.end_margin_widths * best.width_px + tuning.end_margin_px * 2 ** best.level
    probe = pts[-1] + tan[-1] * margin
    u, v = int(round(probe[0])), int(round(probe[1]))
    ends = bool(0 <= u < w and 0 <= v < h and view.valid[v, u])
    width_m = best.width_px * view.metres_per_px
    polarity = SIGN_POLARITY[best.sign]
    curve = TapeCurve(view.to_floor(pts), width_m, best.confidence, ends, polarity,
                      best.channel, tuple(float(f) for f in best.features))
    if track is not None and track.channel == best.channel and track.polarity == polarity:
        rate = tuning.width_learning_rate
        learned = (1 - rate) * track.width_m + rate * width_m
        new = Track(curve.points_m, learned, polarity, best.channel, track.frames + 1, 0)
    else:
        new = Track(curve.points_m, width_m, polarity, best.channel)
    return curve, new


def _strip_ridge(view: FloorView, track: Track, tuning: Tuning):
    """
    Look for the tape across a strip that follows the tracked centreline.

    The strip (stations along the predicted curve, samples along its normals) is read from
    the image with one remap; at each station a bar filter of the learned width (centre box
    against both flanks, by cumulative sums) gives the tape's centre. Returns a candidate
    (ridge points and responses, view pixels) or None.
    """
    t = tuning
    h, w = view.valid.shape
    width = track.width_m / view.metres_per_px
    uv = view.to_pixels(track.points_m)
    prev = _fit(uv, np.ones(len(uv)), width, t)
    band = t.roi_margin_widths * width + t.roi_margin_fraction * min(h, w)
    lo, hi = prev.s_range
    prev = Centreline(prev.origin, prev.tangent, prev.coeffs, (lo - band, hi + band),
                      prev.residual, prev.inlier_fraction)    # dataclasses.replace's, for less
    centres, tangents = sample_many([prev], t.track_stations)
    normals = np.column_stack((-tangents[0, :, 1], tangents[0, :, 0]))
    step = max(width / t.track_samples_per_width, 2.0 * band / t.track_max_samples)
    offs = np.arange(-band, band + step, step)
    pts = centres[0][:, None, :] + offs[None, :, None] * normals[:, None, :]
    inside = (pts[..., 0] >= 0) & (pts[..., 0] <= w - 1) & (pts[..., 1] >= 0) \
        & (pts[..., 1] <= h - 1)
    strip = cv2.remap(view.image, pts[..., 0].astype(np.float32), pts[..., 1].astype(np.float32),
                      cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    q = -POLARITY_SIGN[track.polarity] * channel_image(strip, track.channel)
    n = max(int(round(width / step)), 1)
    half = max(n // 2, 1)
    c = np.concatenate((np.zeros((len(q), 1)), np.cumsum(q, axis=1)), axis=1)

    m = q.shape[1]
    centre_idx = np.arange(half + n // 2, m - half - n + n // 2 + 1)
    count = len(centre_idx)
    if count < 3:
        return None

    def box(start, size):   # mean of q[:, s:s + size] for every s from start (slices: no gather)
        return (c[:, start + size:start + size + count] - c[:, start:start + count]) / size
    first = int(centre_idx[0])
    left = box(first - n // 2 - half, half)
    mid = box(first - n // 2, n)
    right = box(first - n // 2 + n, half)
    resp = np.minimum(mid - left, mid - right)
    resp[~inside[:, first:first + count]] = -np.inf
    best = np.argmax(resp, axis=1)
    peak = resp[np.arange(len(q)), best]
    noise = 1.4826 * median_rows(np.abs(np.diff(q, axis=1))) / np.sqrt(2) + t.noise_floor
    ok = np.isfinite(peak) & (peak > t.edge_noise_k * noise / np.sqrt(half))
    if ok.sum() < t.track_min_stations:
        return None
    where = offs[0] + (centre_idx[best[ok]] - n // 2 + (n - 1) / 2) * step
    found = centres[0][ok] + where[:, None] * normals[ok]
    return Ridge(found, peak[ok], width, 0, POLARITY_SIGN[track.polarity], track.channel)


def _tracked(view: FloorView, track: Track, tuning: Tuning):
    """Search a strip around the tracked centreline; return (best, offset) or None."""
    ridge = _strip_ridge(view, track, tuning)
    if ridge is None:
        return None
    h, w = view.valid.shape
    pad = 2.0 * ridge.width_px + 4
    u0, v0 = np.maximum(np.floor(ridge.points.min(axis=0) - pad), 0).astype(int)
    u1, v1 = np.minimum(np.ceil(ridge.points.max(axis=0) + pad), [w, h]).astype(int)
    origin = np.array([u0, v0], float)
    search = _Search(view.image[v0:v1, u0:u1], view.valid[v0:v1, u0:u1], tuning,
                     track.width_m / view.metres_per_px, _reference(view) - origin)
    search.scored += search._score([replace(ridge, points=ridge.points - origin)],
                                   track.channel)
    best = search.best()
    if best is None or best.confidence < tuning.accept:
        return None
    return best, origin


def _stages(search: _Search, prior: TapePrior, mpx: float):
    """Yield (channel, levels, signs) in the order the prior suggests; every one at the end."""
    t = search.tuning
    widths = search.level_widths()
    every = _levels_for(widths, t.min_width_px, t.max_width_fraction
                        * min(search.image.shape[:2]))
    channels = channel_order(search.image, prior.channel)
    signs = [POLARITY_SIGN[prior.polarity]] if prior.polarity in POLARITY_SIGN else [DARK, LIGHT]
    if prior.width_m:
        near = _levels_for(widths, *(prior.width_m / mpx * 2.0 ** np.array([-1.0, 1.0])))
        first = [lv for lv in every if lv in near]
    else:
        first = [lv for lv in every if lv > 0] or every     # coarse to fine
    rest = [lv for lv in every if lv not in first]
    yield channels[0], first, signs
    yield channels[0], rest, signs
    others = [s for s in (DARK, LIGHT) if s not in signs]
    if others:
        yield channels[0], every, others
    if len(channels) > 1:     # the colour channel that shows the most at a coarse level
        probe = min(t.colour_probe_level, len(widths) - 1)
        peak = {c: float(np.abs(search.response(c, probe).strength).max()
                         / max(search.response(c, probe).noise, 1e-6)) for c in channels[1:]}
        yield max(peak, key=peak.get), every, [DARK, LIGHT]


def all_candidates(view: FloorView, prior: TapePrior = TapePrior(),
                   tuning: Tuning = TUNING) -> list[tuple[TapeCurve, str]]:
    """
    Return every scored candidate of every stage and its rejector's name ('' for none).

    For calibration and inspection: ``find_tape`` reports the best of these.
    """
    search = _Search(np.asarray(view.image), view.valid, tuning,
                     _expected_px(prior, view.metres_per_px), _reference(view),
                     _max_width_px(prior, view.metres_per_px, tuning))
    for channel, levels, signs in _stages(search, prior, view.metres_per_px):
        if levels:
            search.run(channel, levels, signs)
    search.best()                                 # names the floor structure
    return [(_result(s, view, np.zeros(2), 0.0, tuning, None)[0], s.rejected)
            for s in search.scored]


def _expected_px(prior: TapePrior, mpx: float) -> float:
    """Return the width [px] the prior expects (0 when it tells none or only a default)."""
    return prior.width_m / mpx if prior.width_m and prior.width_told else 0.0


def _max_width_px(prior: TapePrior, mpx: float, tuning: Tuning) -> float:
    """Return the widest tape [px] of a view whose scale is known (inf when it is not)."""
    return tuning.max_tape_width_m / mpx if prior.scale_known else math.inf


def _reference(view: FloorView) -> np.ndarray:
    """Return the features' reference point (the floor's origin) in the view's pixels."""
    return view.to_pixels(np.zeros((1, 2)))[0]


def _searched(image: np.ndarray, valid: np.ndarray, prior: TapePrior, mpx: float,
              tuning: Tuning, reference_px: np.ndarray | None = None) -> _Search:
    """Search a view stage by stage, up to the first stage sure enough (early_accept)."""
    search = _Search(image, valid, tuning, _expected_px(prior, mpx), reference_px,
                     _max_width_px(prior, mpx, tuning))
    for channel, levels, signs in _stages(search, prior, mpx):
        if levels:
            search.run(channel, levels, signs)
        best = search.best()
        if best is not None and best.confidence >= tuning.early_accept and \
                (not tuning.stop_explained or _explained(search, best)):
            break
    return search


def _explained(search: _Search, scored: _Scored) -> bool:
    """
    Return whether the view explains a candidate end to end: the stop rule's reason.

    Each end lies at the view's edge (as near as ``end_edge_widths`` widths, or as a ridge
    of its level fades there: ``_result``'s margin) or is a cut (``cut_ends``: the bar ends
    and the floor's level is there past it). A tape found in part (up to a crossing tape, or
    up to where a bend leaves this stage's curve) is not: the next stages may find the whole.
    """
    t = search.tuning
    centres, tangents = sample_many([scored.curve], t.stations)
    _, gaps = _chords_gaps(search.valid, centres.mean(axis=1), tangents.mean(axis=1),
                           np.concatenate((centres[:, 0], centres[:, -1])),
                           np.concatenate((-tangents[:, 0], tangents[:, -1])))
    width = np.array([scored.width_px])
    fade = t.end_margin_widths * width[0] + t.end_margin_px * 2 ** scored.level
    at_edge = gaps <= max(t.end_edge_widths * width[0], fade) \
        + _reach_samples(*search.valid.shape)[1][1]
    if at_edge.all():
        return True
    level_of = np.clip(np.floor(np.log2(max(scored.width_px, 1e-6) / t.profile_min_width_px)),
                       0, level_count(search.image.shape[:2], t.min_level_side_px) - 1)
    cut = cut_ends(search.levels(scored.channel), np.array([int(level_of)]), centres, tangents,
                   width, np.array([scored.sign]), np.array([search.lines[scored.index][3]]),
                   search.valid, t)[0]
    return bool((at_edge | cut).all())


def _explained_depth(scored: _Scored, tuning: Tuning) -> int | None:
    """
    Return the first view row of the part of a candidate's tape its one curve explains.

    None unless the candidate looks like a tape across (its edges seen at most stations) and
    a good share of its ridge lies beyond the curve's extent: the tape goes on, bending more
    than one low-order curve follows (a straight, then a sharp turn far ahead).
    """
    if scored.points is None or len(scored.points) < 2 or \
            scored.features[FEATURES.index('coverage')] < tuning.near_min_coverage:
        return None
    along = (scored.points - scored.curve.origin) @ scored.curve.tangent
    lo, hi = scored.curve.s_range
    if ((along < lo) | (along > hi)).mean() < tuning.near_min_unexplained and \
            scored.features[FEATURES.index('length_ratio')] > tuning.near_max_length_ratio:
        return None
    pts, _ = scored.curve.sample(max(tuning.stations, 2))
    return int(np.floor(np.nanmin(pts[:, 1])))     # image up is forward: the far end's row


def _circle_residual(points: np.ndarray) -> float:
    """Return the largest distance of (N, 2) points from their least-squares circle or line."""
    rel = points - points.mean(axis=0)
    scale = max(float(np.abs(rel).max()), 1e-12)
    rel = rel / scale
    # the line: the smaller principal axis
    line = float(np.abs(rel @ np.linalg.eigh(rel.T @ rel)[1][:, 0]).max())
    a = np.column_stack((rel, np.ones(len(rel))))
    sol, *_ = np.linalg.lstsq(a, -(rel ** 2).sum(axis=1), rcond=None)
    centre = -0.5 * sol[:2]
    r2 = centre @ centre - sol[2]
    circle = float(np.abs(np.linalg.norm(rel - centre, axis=1) - np.sqrt(r2)).max()) \
        if r2 > 0 else np.inf
    return min(line, circle) * scale


def _one_circle(points: np.ndarray, tolerance: float) -> int:
    """Return how many points from the first one circle (or line) follows within tolerance."""
    keep = len(points)
    if _circle_residual(points) <= tolerance:
        return keep
    lo, hi = min(4, keep), keep          # a circle needs three points, one more to be tested
    while hi - lo > 1:                   # the residual grows with the points taken
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if _circle_residual(points[:mid]) <= tolerance else (lo, mid)
    return lo


def _near_kept(curve: TapeCurve, track: Track, tuning: Tuning) -> tuple[TapeCurve, Track]:
    """
    Return the tape from its near end as far as one circle follows it, and its track.

    Only when the features' reference (the floor's origin) lies behind the tape's near end
    (a forward camera's view): the features are then the near part's tangent carried back,
    which the tape's far bends would tilt. A reference along the tape keeps it whole.
    """
    pts = curve.points_m
    if len(pts) < 2 or float(-pts[0] @ (pts[1] - pts[0])) > 0.0:
        return curve, track
    keep = _one_circle(pts, tuning.near_circle_widths * curve.width_m)
    if keep == len(pts):
        return curve, track
    curve = replace(curve, points_m=curve.points_m[:keep], ends_in_view=False)  # it goes on
    return curve, replace(track, points_m=curve.points_m)


def _same_tape(scored: _Scored, near: _Scored, row: int, tuning: Tuning) -> bool:
    """Return whether the near view's tape is the candidate's (along it, within its width)."""
    ours, _ = scored.curve.sample(max(tuning.stations, 2))
    ours = ours[ours[:, 1] >= row]                  # its stations in the near view
    if len(ours) < 3:
        return False
    theirs, _ = near.curve.sample(4 * max(tuning.stations, 2))
    theirs = theirs + np.array([0.0, row])
    apart = np.linalg.norm(ours[:, None, :] - theirs[None, :, :], axis=2).min(axis=1)
    return bool(np.median(apart) <= tuning.near_match_widths * scored.width_px)


def _near_part(search: _Search, view: FloorView, prior: TapePrior, tuning: Tuning):
    """
    Search the view again up to the far end of the tape one curve explains, or nearer.

    The evidence of a tape that bends beyond what one curve follows is poor over the whole
    view (the curve covers a part of the tape and of the view); the features need only the
    near part, so the view beyond it is left out: first beyond the candidate's curve, then
    beyond half the view's depth, a quarter, ... while it holds a few tape widths. The near
    view's tape must be the candidate's. Returns (best, near view, offset) or None.
    """
    h = view.valid.shape[0]
    # the features are measured at the floor's origin: the near view reaches it (or the
    # view's near edge, when it lies behind)
    reference_row = view.to_pixels(np.zeros((1, 2)))[0, 1]
    tried = set()
    ranked = sorted((s for s in search.scored if not s.rejected), key=lambda s: -s.confidence)
    # the tape-like candidates of the whole view (their edges seen at most stations)
    tapes = [s for s in ranked if s.features[FEATURES.index('coverage')]
             >= tuning.near_min_coverage]
    # a bent candidate's curve follows its bend: the tapes one curve does not follow are
    # among those ranked by their chord
    for scored in [s for s in ranked if not s.bent][:tuning.near_candidates]:
        row = _explained_depth(scored, tuning)
        if row is None:
            continue
        least = tuning.near_min_depth_widths * scored.width_px
        rows = [row] + [int(h - h / 2 ** k) for k in range(1, 8) if h / 2 ** k >= least]
        for row in rows:
            if row in tried or not 0 < row < min(h, reference_row) or h - row < least:
                continue
            tried.add(row)
            near = _searched(np.asarray(view.image)[row:], view.valid[row:], prior,
                             view.metres_per_px, tuning, _reference(view) - [0.0, row])
            best = near.best()
            if best is not None and best.confidence >= tuning.accept and \
                    any(_same_tape(seen, best, row, tuning) for seen in tapes):
                valid = view.valid.copy()
                valid[:row] = False                   # the tape goes on beyond: no end there
                return best, replace(view, valid=valid), np.array([0.0, row])
    return None


def find_tape(view: FloorView, prior: TapePrior, track: Track | None, tuning: Tuning = TUNING,
              forward_hint: float = 0.0) -> tuple[TapeCurve | None, Track | None, str]:
    """Find the tape in a floor view (None and a reason when there is none); the new track."""
    image = np.asarray(view.image)
    if image.dtype != np.uint8 or image.ndim not in (2, 3) or min(image.shape[:2]) < \
            4 * tuning.min_level_side_px or not view.metres_per_px > 0:
        return None, track, (f'bad floor view: {image.dtype} {image.shape}, '
                             f'{view.metres_per_px} m/px')
    if track is not None:
        found = _tracked(view, track, tuning)
        if found is not None:
            curve, new = _result(found[0], view, found[1], forward_hint, tuning, track)
            if track.near:     # a tape that bends beyond one circle: still its near part
                curve, new = _near_kept(curve, replace(new, near=True), tuning)
            return curve, new, 'tracked'
    search = _searched(image, view.valid, prior, view.metres_per_px, tuning, _reference(view))
    best = search.best()
    if (best is None or best.confidence < tuning.accept) and tuning.near_retry:
        near = _near_part(search, view, prior, tuning)
        if near is not None:
            # the stations as dense along the tape as the full view's: a window of it holds
            # as many of them (the near part is longer than the view's own tape)
            spacing = tuning.near_station_spacing_widths * near[0].width_px
            stations = int(np.ceil(near[0].curve.length() / spacing))
            curve, new = _result(near[0], near[1], near[2], forward_hint, tuning, None,
                                 stations)
            return (*_near_kept(curve, replace(new, near=True), tuning), 'found (near part)')
    if best is None or best.confidence < tuning.accept:
        lost = None if track is None or track.misses + 1 > tuning.max_misses \
            else replace(track, misses=track.misses + 1)
        if best is None:
            why = ('floor structure: ' + ', '.join(sorted({s.rejected for s in search.scored}))
                   if search.scored else 'no ridge')
            return None, lost, f'no tape ({why})'
        return None, lost, f'no tape (best confidence {best.confidence:.2f} < {tuning.accept})'
    curve, new = _result(best, view, np.zeros(2), forward_hint, tuning, None)   # a new track
    return curve, new, 'found'
