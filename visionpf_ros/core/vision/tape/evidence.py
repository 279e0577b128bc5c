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
Stages 5-6: evidence for all candidates at once, the calibrated score and the rejectors.

Every candidate's centreline is sampled at the same number of stations; at each station a
cross-section profile of the same number of samples (scaled to the candidate's width) is read
with one remap per pyramid level. From these profiles come, for all candidates at once: both
edges, the width and its consistency, the contrast to noise, the coverage of the curve, the
curve's length against the visible chord of the view, how far its nearer end stays from the
view's edge (a tape comes into view at an edge; a stain need not), how flat the profile's
top is (a tape is a bar; a light spot or a penumbra is a smooth bump), how much wider or
narrower than expected the width is (the prior's or the tracked width: log-ratios, 0 when none
is known), how far beyond the seen curve the reference point lies, in curve lengths (the
features there are extrapolated: an arc seen far ahead of a forward camera; a mount's error
grows with that lever arm), and how much the curve turns beyond the one bend a tape makes
in view (a tape's heading goes one way, or one way and back in an S-bend; a poor fit's
wiggles to and fro: ``turning``), counted up to ``max_turning``, and how much shorter than
the view's chord a curve off the view's edge is, as a log-ratio (a tape comes into view at an
edge and spans the view or ends in it; a short curve floating inside is a dash or a stain: on
the dev seeds lines under a fifth of the chord are almost never the tape, however clear, and
the length's linear weight alone lets a short clear dash through). A logistic model
(coefficients in ``confidence.json``, fitted by ``fit_confidence.py``) turns them into a
probability. The detector reports it recalibrated for the mount whose features it reports,
once they are measured (``reported_confidence``: the reported line's calibration).
"""

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from .ridges import median_rows
from .view import Tuning

FEATURES = ('log_cnr', 'coverage', 'length_ratio', 'width_spread', 'residual', 'relative_contrast',
            'edge_balance', 'edge_gap', 'flat_top', 'wider', 'narrower', 'extrapolation',
            'turning', 'shortness')


@dataclass(frozen=True)
class Evidence:
    """The evidence of C candidates (arrays of length C) and their refined geometry."""

    features: np.ndarray   # (C, len(FEATURES))
    width_px: np.ndarray   # refined from the cross-section edges
    contrast: np.ndarray   # grey levels, positive for the candidate's polarity
    offsets: np.ndarray    # (C, K) centre correction along the normal [px]
    valid_stations: np.ndarray  # (C, K) bool: both edges seen


def profiles(levels: list[np.ndarray], level_of: np.ndarray, centres: np.ndarray,
             normals: np.ndarray, widths: np.ndarray, tuning: Tuning) -> np.ndarray:
    """Return (C, K, M) cross-section profiles, each read at its candidate's pyramid level."""
    m = tuning.profile_samples
    offs = profile_offsets(tuning.profile_half_widths, m)
    present = set(level_of.tolist())
    if len(present) == 1:       # one level (a tracked frame's candidate): no selection
        return _remapped(levels, present.pop(), offs, centres, normals, widths)
    out = np.empty(centres.shape[:2] + (m,), np.float32)
    for level in sorted(present):
        sel = level_of == level
        out[sel] = _remapped(levels, level, offs, centres[sel], normals[sel], widths[sel])
    return out


def _remapped(levels, level: int, offs: np.ndarray, centres: np.ndarray, normals: np.ndarray,
              widths: np.ndarray) -> np.ndarray:
    """Return the level's grey values at the (C, K) stations' cross-sections, (C, K, M)."""
    # each coordinate apart (contiguous maps, no (C, K, M, 2) points), the same sums and
    # products as centre + (offset * width) * normal; x / 1.0 is x: level 0 divides by none
    across = offs[None, None, :] * widths[:, None, None]
    x = centres[:, :, None, 0] + across * normals[:, :, None, 0]
    y = centres[:, :, None, 1] + across * normals[:, :, None, 1]
    if level:
        x, y = x / 2.0 ** level, y / 2.0 ** level
    c, k, m = x.shape
    return cv2.remap(levels[level], x.astype(np.float32).reshape(c * k, m),
                     y.astype(np.float32).reshape(c * k, m), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE).reshape(c, k, m)


@lru_cache(maxsize=8)
def profile_offsets(half_widths: float, samples: int) -> np.ndarray:
    """Return the profile's sample offsets across the tape [widths] (read only, cached)."""
    offs = np.linspace(-half_widths, half_widths, samples)
    offs.flags.writeable = False
    return offs


def evidence(prof: np.ndarray, signs: np.ndarray, widths: np.ndarray, residual: np.ndarray,
             length: np.ndarray, chord: np.ndarray, gap: np.ndarray, tuning: Tuning,
             expected_width: float = 0.0, beyond: np.ndarray | None = None,
             turning: np.ndarray | None = None, features: bool = True) -> Evidence:
    """
    Measure the evidence of all candidates from their profiles (vectorised).

    ``features`` False: only the cross-sections (refined widths, contrast, centre offsets,
    stations with both edges), the features NaN; the other arguments are not read.

    ``expected_width`` [px] is the width the prior or the track expects (0: none known);
    ``beyond`` [px] how far the reference point lies beyond each curve's ends (None: nowhere);
    ``turning`` [rad] each curve's turn beyond one bend (``turning``; None: none).
    """
    # np.mean's and np.std's sums and divisions without their wrappers, on slices of the
    # contiguous inside and outside runs, each side's mean shared with its spread
    parts = profile_parts(tuning.profile_half_widths, prof.shape[2], tuning.inside_half_widths,
                          tuning.outside_from_widths, tuning.shoulder_widths)
    offs, inside, left, right, n_in, n_l, n_r, core, shoulder = parts
    p = -prof * signs[:, None, None]              # the tape up, the floor down, either polarity
    inn = np.add.reduce(p[:, :, inside], axis=2) / n_in
    side_l, side_r = p[:, :, left], p[:, :, right]
    lft = np.add.reduce(side_l, axis=2, keepdims=True) / n_l
    rgt = np.add.reduce(side_r, axis=2, keepdims=True) / n_r
    sides = spread_about(side_l, lft, n_l) + spread_about(side_r, rgt, n_r)
    noise = np.maximum(0.5 * sides, tuning.noise_floor)
    lft, rgt = lft[:, :, 0], rgt[:, :, 0]
    noise_c = median_rows(noise)
    step_l, step_r = inn - lft, inn - rgt
    least = tuning.edge_noise_k * noise_c[:, None]
    both = (step_l > least) & (step_r > least)
    contrast_k = np.minimum(step_l, step_r)
    contrast = median_rows(contrast_k)
    count = np.add.reduce(both, axis=1)
    # width and centre by the area above the floor level, between half-contrast samples
    floor = 0.5 * (lft + rgt)
    height = np.maximum(inn - floor, 1e-6)
    frac = np.minimum((p - floor[:, :, None]) / height[:, :, None], 1)
    frac = frac * core
    step = (offs[1] - offs[0]) * widths
    area = np.add.reduce(frac, axis=2)
    width_k = area * step[:, None]
    centre_k = np.add.reduce(frac * offs, axis=2) / np.maximum(area, 1e-6) * widths[:, None]
    width = np.where(count > 0, masked_median(width_k, both, count), widths)
    if not features:
        return Evidence(np.full((len(p), len(FEATURES)), np.nan), np.clip(width, 1.0, None),
                        contrast, centre_k, both)
    coverage = np.add.reduce(both, axis=1, dtype=float) / both.shape[1]
    spread = np.where(count >= 2,
                      masked_median(np.abs(width_k - width[:, None]), both, count) / width, 1.0)
    base = np.maximum(np.add.reduce(np.abs(floor), axis=1) / floor.shape[1],
                      tuning.contrast_base_floor)
    stronger = np.maximum(np.maximum(step_l, step_r), 1e-6)
    balance = median_rows(contrast_k / stronger)
    # a tape is a bar: as bright (dark) just inside its edges as at its centre; a light spot,
    # a penumbra or a stain is a smooth bump that falls off from its centre
    n_sh = int(shoulder.sum())
    flat = median_rows((np.add.reduce(p[:, :, shoulder], axis=2) / n_sh - floor) / height
                       ) if n_sh else np.ones(len(p))
    c = len(p)
    feats = np.column_stack((
        np.log1p(np.maximum(contrast, 0) / noise_c),
        coverage,
        np.clip(length / np.maximum(chord, 1.0), 0, 1.5),
        np.clip(np.nan_to_num(spread, nan=1.0), 0, 1),
        np.clip(residual / np.maximum(width, 1.0), 0, 2),
        np.clip(contrast / base, -1, 2),
        np.clip(balance, -1, 1),
        np.clip(gap / np.maximum(chord, 1.0), 0, 1),
        np.clip(flat, -1, 1.5),
        *width_ratio(width, expected_width, tuning),
        np.clip((np.zeros(c) if beyond is None else beyond) / np.maximum(length, 1.0),
                0, tuning.max_extrapolation),
        np.clip(np.zeros(c) if turning is None else turning, 0, tuning.max_turning),
        shortness(length, chord, gap, width, tuning)))
    return Evidence(feats, np.clip(width, 1.0, None), contrast, centre_k, both)


def with_chord(ev: Evidence, length: np.ndarray, chord: np.ndarray, gap: np.ndarray,
               tuning: Tuning) -> Evidence:
    """
    Return :func:`evidence`'s result measured against another chord (the same profiles).

    Only the features the chord enters are measured again (``length_ratio``, ``edge_gap``,
    ``shortness``), by the same expressions: the others, the widths, contrast and offsets
    are the profiles' and stay as they are.
    """
    feats = ev.features.copy()
    # the clipped width is the refined one wherever shortness's floor of 1 px reads it
    feats[:, FEATURES.index('length_ratio')] = np.clip(length / np.maximum(chord, 1.0), 0, 1.5)
    feats[:, FEATURES.index('edge_gap')] = np.clip(gap / np.maximum(chord, 1.0), 0, 1)
    feats[:, FEATURES.index('shortness')] = shortness(length, chord, gap, ev.width_px, tuning)
    return Evidence(feats, ev.width_px, ev.contrast, ev.offsets, ev.valid_stations)


def spread_about(side: np.ndarray, mean: np.ndarray, n: int) -> np.ndarray:
    """Return np.std(side, axis=-1) from its mean (kept dims) and count: numpy's own steps."""
    x = side - mean
    x *= x
    return np.sqrt(np.add.reduce(x, axis=-1) / n)


def _run(mask: np.ndarray) -> slice | np.ndarray:
    """Return a slice of a mask's one contiguous run of True (the mask itself if not one)."""
    at = np.flatnonzero(mask)
    if len(at) and at[-1] - at[0] + 1 == len(at):
        return slice(int(at[0]), int(at[-1]) + 1)
    return mask


@lru_cache(maxsize=8)
def profile_parts(half_widths: float, samples: int, inside_widths: float,
                  outside_widths: float, shoulder_widths: float) -> tuple:
    """
    Return the profile's offsets and where its parts lie (read only, cached).

    (offsets, inside, left, right: slices or masks; the inside's and the sides' sample counts;
    the core mask the width's area sums; the shoulder mask between inside and the bar's top).
    """
    offs = profile_offsets(half_widths, samples)
    inside = np.abs(offs) <= inside_widths
    left, right = offs <= -outside_widths, offs >= outside_widths
    core = np.abs(offs) <= 0.5 * (1 + outside_widths)
    shoulder = (np.abs(offs) > inside_widths) & (np.abs(offs) <= shoulder_widths)
    for mask in (core, shoulder):
        mask.flags.writeable = False
    return (offs, _run(inside), _run(left), _run(right), int(inside.sum()), int(left.sum()),
            int(right.sum()), core, shoulder)


def shortness(length: np.ndarray, chord: np.ndarray, gap: np.ndarray, width: np.ndarray,
              tuning: Tuning) -> np.ndarray:
    """
    Return how much shorter than the view's chord each curve is that stays off the view's edge.

    log(chord / length), clipped, counted in full once the nearer end lies ``off_edge_widths``
    widths or more inside the view (a short curve from the edge is a tape's end coming into
    view; a short curve floating inside it is a dash, a stain or a piece).
    """
    short = np.clip(np.log(np.maximum(chord, 1.0) / np.maximum(length, 1e-6)), 0,
                    tuning.max_shortness)
    return short * np.clip(gap / (tuning.off_edge_widths * np.maximum(width, 1.0)), 0, 1)


def turning(tangents: np.ndarray) -> np.ndarray:
    """
    Return how much each curve turns beyond the one bend a tape makes in view [rad].

    A tape's heading along its length goes one way (a straight tape, an arc, a straight tape
    running into a bend) or one way and back (an S-bend): at most one turning point. Its
    total absolute turn is then what the heading's start, that turning point and its end
    span. A curve that follows noise wiggles: its heading turns to and fro, and the total
    turn beyond the best such span is its wiggle (0 for a clean bend however sharp).
    Vectorised over the (C, K) stations' unit tangents.
    """
    heading = np.unwrap(np.arctan2(tangents[..., 1], tangents[..., 0]), axis=1)
    total = np.abs(np.diff(heading, axis=1)).sum(axis=1)
    one_bend = np.abs(heading - heading[:, :1]) + np.abs(heading[:, -1:] - heading)
    return np.maximum(total - one_bend.max(axis=1), 0.0)


def width_ratio(width: np.ndarray, expected: float,
                tuning: Tuning) -> tuple[np.ndarray, np.ndarray]:
    """
    Return how much wider and how much narrower than expected each candidate is.

    log(width / expected) split at 0 (either side may weigh differently: a prior's width
    is often a wide tape's), clipped; both 0 when no width is expected.
    """
    if not expected > 0:
        return np.zeros(len(width)), np.zeros(len(width))
    ratio = np.log(np.maximum(width, 1e-6) / expected)
    return (np.clip(ratio, 0, tuning.max_width_ratio),
            np.clip(-ratio, 0, tuning.max_width_ratio))


def masked_median(values: np.ndarray, mask: np.ndarray,
                  count: np.ndarray | None = None) -> np.ndarray:
    """
    Return the median of each row's masked values (nan where a row has none).

    ``count``: the mask's count per row, when known.
    """
    v = np.sort(np.where(mask, values, np.inf), axis=1)
    if count is None:
        count = mask.sum(axis=1)
    lo = np.maximum((count - 1) // 2, 0)
    hi = np.maximum(count // 2, 0)
    rows = np.arange(len(v))
    mid = 0.5 * (v[rows, lo] + v[rows, np.minimum(hi, v.shape[1] - 1)])
    return np.where(count > 0, mid, np.nan)


def load_model(path: Path) -> tuple[np.ndarray, float]:
    """Return the logistic model's weights (per feature) and bias from its JSON file."""
    data = json.loads(Path(path).read_text())
    names = tuple(data['features'])
    if names != FEATURES:
        raise ValueError(f'{path}: features {names} are not {FEATURES}')
    return np.array(data['weights'], float), float(data['bias'])


def confidence(features: np.ndarray, model: tuple[np.ndarray, float]) -> np.ndarray:
    """Return the calibrated probability of each candidate's being the tape."""
    weights, bias = model
    return 1.0 / (1.0 + np.exp(-(features @ weights + bias)))


# the reported line's calibration: the camera whose features are reported, and its terms
MOUNTS = ('downward', 'virtual')
# 'score': logit(score); 'sigma': sigma_ratio; 'bias'; 'score_sigma': logit(score) times
# sigma_ratio (the score's scale falls as the features' sigma grows, through the gate)
REPORTED_TERMS = ('score', 'sigma', 'bias', 'score_sigma')


def load_reported(path: Path) -> dict[str, np.ndarray]:
    """
    Return the reported line's calibration per mount (``MOUNTS``): weights of ``REPORTED_TERMS``.

    A model file without it (fitted before round 7) leaves the finder's score as it is (1, 0, 0).
    """
    data = json.loads(Path(path).read_text()).get('reported', {})
    return {m: np.array([float(data.get(m, {}).get(n, 1.0 if n == 'score' else 0.0))
                         for n in REPORTED_TERMS]) for m in MOUNTS}


@lru_cache(maxsize=4)
def reported_model(name: str) -> dict[str, np.ndarray]:
    """Return the reported line's calibration of the model file ``name`` (in this package)."""
    return load_reported(Path(__file__).with_name(name))


def sigma_ratio(sigma_theta: float, tolerance: float, tuning: Tuning) -> float:
    """
    Return log(sigma_theta / tolerance), clipped: the features' own direction error in tolerances.

    The centreline's covariance grows where its direction is extrapolated (a tape seen far off
    the reference point, a short or bent piece) and says so before the line is wrong.
    """
    ratio = max(sigma_theta, 1e-12) / tolerance
    return min(max(math.log(ratio), tuning.sigma_ratio_log_range[0]),
               tuning.sigma_ratio_log_range[1])


def reported_confidence(score: float, sigma_theta: float, virtual: bool,
                        model: dict[str, np.ndarray], tuning: Tuning) -> float:
    """
    Return the probability that the reported line is right, from the finder's and its features.

    The finder's ``score`` (its logit) is recalibrated per mount (a virtual camera's features,
    extrapolated from a tilted view, are right less often at the same score than a downward
    camera's) with ``sigma_ratio`` of the features' direction sigma (``sigma_theta`` [rad], the
    centreline's covariance) to that mount's tolerance: a logistic model of the two. The
    shipped terms scale the logit by (score + score_sigma x ratio), through the gate: a line
    whose features are uncertain is brought towards 0.5, never across it.
    """
    p = min(max(score, 1e-9), 1.0 - 1e-9)
    tolerance = math.radians(tuning.right_theta_virtual_deg if virtual else tuning.right_theta_deg)
    a, w, b, c = model[MOUNTS[1] if virtual else MOUNTS[0]]
    ratio = sigma_ratio(sigma_theta, tolerance, tuning)
    z = (a + c * ratio) * math.log(p / (1.0 - p)) + w * ratio + b
    return 1.0 / (1.0 + math.exp(-min(max(z, -50.0), 50.0)))


def floor_structure(directions: np.ndarray, centres: np.ndarray, widths: np.ndarray,
                    contrast: np.ndarray, signs: np.ndarray, strong: np.ndarray,
                    tuning: Tuning, max_width_px: float = math.inf) -> np.ndarray:
    """
    Name the candidates that look like floor structure ('' for none).

    ``twin``: another strong line of the same polarity, width and contrast runs parallel at
    least a few widths away (plank seams, sheet seams: the tape is one of a kind).
    ``grid``: lines of the same width and contrast cross it (tile grout).
    ``thin``: narrower, measured at its edges, than the narrowest tape looked for (a crack,
    a seam).
    ``wide``: wider than ``max_tape_width_m`` where the view's scale is known
    (``max_width_px`` in the view's pixels; inf: not known): a box's edge, a shadow, a board.
    """
    n = len(widths)
    names = np.full(n, '', dtype=object)
    if tuning.reject_thin:
        names[widths < tuning.thin_fraction * tuning.min_width_px] = 'thin'
    if tuning.reject_wide:
        names[widths > max_width_px] = 'wide'
    if n < 2:
        return names
    cos = np.abs(directions @ directions.T)
    wide, narrow = np.maximum.outer(widths, widths), np.minimum.outer(widths, widths)
    ratio_w = wide / narrow
    c = np.maximum(contrast, 1e-6)
    ratio_c = np.maximum(c[:, None], c[None, :]) / np.minimum(c[:, None], c[None, :])
    alike = (ratio_w <= tuning.twin_width_ratio) & (ratio_c <= tuning.twin_contrast_ratio) \
        & (signs[:, None] == signs[None, :]) & strong[None, :] & strong[:, None]
    np.fill_diagonal(alike, False)
    rel = centres[None, :, :] - centres[:, None, :]
    normals = np.column_stack((-directions[:, 1], directions[:, 0]))
    apart = np.abs(np.einsum('ijk,ik->ij', rel, normals)) \
        >= tuning.twin_min_separation_widths * np.maximum(widths[:, None], widths[None, :])
    parallel = cos >= np.cos(np.radians(tuning.twin_angle_deg))
    across = cos <= np.sin(np.radians(tuning.grid_angle_deg))
    if tuning.reject_twins:
        names[(alike & parallel & apart).any(axis=1)] = 'twin'
    if tuning.reject_grid:
        crossing = alike & across
        grid = crossing.any(axis=1) & ((alike & parallel & apart).any(axis=1)
                                       | (crossing.sum(axis=1) >= 2))
        names[grid] = 'grid'
    return names
