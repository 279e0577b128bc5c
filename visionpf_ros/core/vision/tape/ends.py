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
A candidate's visible ends: where the tape itself stops inside the view.

A tape comes into view at the view's edge and runs on to the next edge, or ends on the floor
in view. Its end is a cut across the whole tape: up to it the bar is there with both edges
at its full contrast, past it there is floor. A ridge that fades out (a stain, a smudge, the
tail of a shadow) has no such cut: its contrast falls off before its ridge stops. The length
evidence compares a candidate's length with the view's chord along it; for a tape that ends
in view the chord it can cover stops at that end (:func:`cut_ends`).
"""

import numpy as np

from .evidence import profile_parts, profiles, spread_about
from .ridges import nearest_pixels
from .view import Tuning


def past_end(centres: np.ndarray, tangents: np.ndarray, along: np.ndarray,
             curl_stations: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """
    Return points (C, P, 2) ``along`` (C, P) [px] past each curve's last station, and tangents.

    On along the curve's last direction and curvature (its heading's change over the last
    ``curl_stations`` of its (C, K, 2) stations): a bend that goes on is followed, not left.
    Negative distances lie before the last station, on the same circle.
    """
    heading = np.arctan2(tangents[..., 1], tangents[..., 0])
    back = max(centres.shape[1] - 1 - curl_stations, 0)
    turn = np.angle(np.exp(1j * (heading[:, -1] - heading[:, back])))
    arc = np.linalg.norm(np.diff(centres[:, back:], axis=1), axis=2).sum(axis=1)
    curl = (turn / np.maximum(arc, 1e-9))[:, None]                   # [1/px]
    h0 = heading[:, -1][:, None]
    phi = h0 + curl * along
    bent = np.abs(curl * along) > 1e-6
    k = np.where(bent, curl, 1.0)
    du = np.where(bent, (np.sin(phi) - np.sin(h0)) / k, np.cos(h0) * along)
    dv = np.where(bent, (np.cos(h0) - np.cos(phi)) / k, np.sin(h0) * along)
    points = centres[:, -1][:, None, :] + np.stack((du, dv), axis=-1)
    return points, np.stack((np.cos(phi), np.sin(phi)), axis=-1)


def cut_ends(levels, level_of: np.ndarray, centres: np.ndarray, tangents: np.ndarray,
             widths: np.ndarray, signs: np.ndarray, contrast: np.ndarray, valid: np.ndarray,
             tuning: Tuning, length: np.ndarray | None = None) -> np.ndarray:
    """
    Return (C, 2) bools: whether each candidate's first and last station is the tape's end.

    Cross-sections are read just inside each end (``end_inside_widths``) and past it along
    the curve's last direction and curvature (``end_outside_widths``), at the candidate's
    width and pyramid level. An end is cut when the inside one shows the bar with both edges
    at least ``end_contrast_share`` of the candidate's contrast, and every one past it lies
    on the valid view and shows the floor beside the tape inside: its middle and its sides
    within ``edge_noise_k`` noise of that floor's level. Only on candidates at least
    ``end_min_length_widths`` long (``length``: their lengths along the stations, when known).
    """
    c = len(centres)
    if c == 0:
        return np.zeros((0, 2), bool)
    steps = np.concatenate(([-tuning.end_inside_widths], tuning.end_outside_widths))
    along = steps[None, :] * widths[:, None]                         # (C, P) [px]
    p = len(steps)
    # both ends in one pass: the first end is the last of the curve run backwards
    ends = past_end(np.concatenate((centres[:, ::-1], centres)),
                    np.concatenate((-tangents[:, ::-1], tangents)),
                    np.concatenate((along, along)))
    probes = ends[0].reshape(2, c, p, 2).transpose(1, 0, 2, 3)      # (C, 2, P, 2)
    out = ends[1].reshape(2, c, p, 2).transpose(1, 0, 2, 3)
    normals = np.stack((-out[..., 1], out[..., 0]), axis=-1)
    prof = profiles(levels, level_of, probes.reshape(c, 2 * p, 2),
                    normals.reshape(c, 2 * p, 2), widths, tuning).reshape(c, 2, p, -1)
    # np.mean's and np.std's steps without their wrappers, on the profile's runs
    parts = profile_parts(tuning.profile_half_widths, prof.shape[-1], tuning.inside_half_widths,
                          tuning.outside_from_widths, tuning.shoulder_widths)
    _, inside, left, right, n_in, n_l, n_r = parts[:7]
    bar = -prof * signs[:, None, None, None]          # the tape up, the floor down
    inn = np.add.reduce(bar[..., inside], axis=-1) / n_in
    side_l, side_r = bar[..., left], bar[..., right]
    lft = np.add.reduce(side_l, axis=-1, keepdims=True) / n_l
    rgt = np.add.reduce(side_r, axis=-1, keepdims=True) / n_r
    spread = spread_about(side_l, lft, n_l) + spread_about(side_r, rgt, n_r)
    noise = np.maximum(0.5 * spread, tuning.noise_floor)
    lft, rgt = lft[..., 0], rgt[..., 0]
    step = np.minimum(inn - lft, inn - rgt)            # the bar over the floor on both sides
    strong = np.maximum(tuning.end_contrast_share * contrast, 0.0)[:, None]
    tape_inside = (step[..., 0] >= strong) & (step[..., 0] > tuning.edge_noise_k * noise[..., 0])
    # past the end the floor goes on: in the middle and at the sides the level of the floor
    # beside the tape just inside (an object over the tape, another tape across it are no
    # end); read near the end only: farther, a lighting gradient or a shadow changes it
    floor_in = 0.5 * (lft[..., :1] + rgt[..., :1])
    near = tuning.edge_noise_k * noise[..., :1]
    floor_past = (np.abs(inn[..., 1:] - floor_in) <= near) \
        & (np.abs(0.5 * (lft + rgt)[..., 1:] - floor_in) <= near)
    h, w = valid.shape
    u, v = nearest_pixels(probes[..., 1:, 0]), nearest_pixels(probes[..., 1:, 1])
    seen = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    seen &= valid[np.minimum(np.maximum(v, 0), h - 1), np.minimum(np.maximum(u, 0), w - 1)]
    past = floor_past & seen
    # a blob a few widths long is no tape running into view, whatever its ends
    if length is None:
        length = np.linalg.norm(np.diff(centres, axis=1), axis=2).sum(axis=1)
    long = length >= tuning.end_min_length_widths * widths
    return tape_inside & past.all(axis=-1) & long[:, None]


def chord_to_end(chord: np.ndarray, length: np.ndarray, gaps: np.ndarray, cut: np.ndarray,
                 at_edge: np.ndarray, least: float = 0.0) -> np.ndarray:
    """
    Return the chord a tape can cover: up to its end when it ends in view.

    ``gaps`` (C, 2): how far the view goes on past each end; ``at_edge`` (C,): the largest
    gap of an end at the view's edge. A tape comes into view at an edge: the chord stops at
    the cut end only when the candidate's other end is at the edge (a piece lying inside
    the view, a tape branching off another, is measured against the whole chord), and
    never shorter than ``least`` of the whole chord (a piece that short next to an edge, its
    end cut by an object over the tape, is no more a tape than a stain).
    """
    far = np.argmax(gaps, axis=1)
    rows = np.arange(len(chord))
    ends = cut[rows, far] & (gaps[rows, 1 - far] <= at_edge)
    return np.where(ends, np.maximum(chord - gaps[rows, far], np.maximum(length, least * chord)),
                    chord)
