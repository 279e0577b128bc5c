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

"""Line candidates in a connected component (PCA, sequential RANSAC) and the fit's pieces."""
from __future__ import annotations

import math

import numpy as np

from .numeric import median_1d, minus_point, support_and_extent, weighted_axis
from .search import Candidate


# RANSAC: points sampled from a large component, pairs of sample points drawn (fractions of the
# count; drawn once, so that every frame is detected the same way whatever came before it)
_RANSAC_SAMPLE = np.sort(np.random.default_rng(0).random(400))
_RANSAC_PAIRS = np.random.default_rng(1).random((2, 128))
_RANSAC_BLOCK = 200      # sample points scored at once
# a piece of the fit's band beyond a gap of this many widths must be a stretch of the same tape
# (beyond an occluder) to stay in the fit: this long, this parallel, this close to its centre
_PIECE_GAP = 2.0
_PIECE_MIN_LENGTH = 2.0
_PIECE_MAX_ANGLE = math.radians(5.0)
_PIECE_MAX_OFFSET = 0.25


def fit_candidates(pts: np.ndarray, half_band: float, scale: int,
                   min_points: int) -> list[Candidate]:
    """
    Lines in one connected component.

    One for a clean strip; for crossing tapes (or a blob on the tape) sequential RANSAC
    gives the best line and then the best of the rest.
    """
    found: list[Candidate] = []
    while len(pts) >= max(3, min_points) and len(found) < 2:
        centre, direction, _, rel = weighted_axis(pts)   # rel = pts - centre
        normal = np.array([-direction[1], direction[0]])
        inl = np.abs(rel @ normal) <= half_band
        count = np.count_nonzero(inl)
        if count / len(inl) < 0.9 and len(pts) >= 10:   # = inl.mean()
            best = _ransac(pts, half_band)
            if best is not None:
                nrm = np.array([-best[1][1], best[1][0]])
                inl = np.abs(minus_point(pts, best[0]) @ nrm) <= half_band
                if np.count_nonzero(inl) >= 3:
                    centre, direction, _, _ = weighted_axis(pts.compress(inl, axis=0))
                    normal = np.array([-direction[1], direction[0]])
                    rel = minus_point(pts, centre)
                    inl = np.abs(rel @ normal) <= half_band
                count = np.count_nonzero(inl)
        if count < 3:
            break
        support, _, _ = support_and_extent(rel.compress(inl, axis=0) @ direction,
                                           bin_px=float(scale))
        found.append(Candidate(centre, direction, support))
        pts = pts.compress(~inl, axis=0)
    return found


def _ransac(pts: np.ndarray, half_band: float) -> tuple[np.ndarray, np.ndarray] | None:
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


def same_tape(inl: np.ndarray, rel: np.ndarray, proj: np.ndarray, direction: np.ndarray,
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
            _, piece_dir, piece_rms, _ = weighted_axis(inl.take(idx, axis=0))
            # a short piece's own direction is uncertain: 3 standard errors of its fit
            spread = 3.0 * math.sqrt(12.0 / (b - a)) * piece_rms / length
            ok = (abs(piece_dir @ normal) <= math.sin(max(_PIECE_MAX_ANGLE, math.atan(spread)))
                  and abs(median_1d(rel.take(idx, axis=0) @ normal))
                  <= _PIECE_MAX_OFFSET * width)
        if not ok:
            keep[idx] = False
    return None if keep.all() else keep
