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
The tape finder's evidence and rejectors: what each rejects, and that a real tape passes.

Views are drawn here, not taken from the benchmark: a grey floor with noise, a tape drawn
anti-aliased, and for a tilted camera's view the part that sees no floor filled as the remap
fills it (each row's border pixel repeated).
"""

import dataclasses

import cv2
import numpy as np

from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING, find_tape
from visionpf_ros.core.vision.tape.evidence import FEATURES
from visionpf_ros.core.vision.tape.finder import all_candidates

MPX = 0.002
SHAPE = (480, 640)


def floor(noise: float = 3.0, seed: int = 0, level: float = 170.0) -> np.ndarray:
    """Return a plain grey floor with Gaussian noise (float, to draw on)."""
    return level + np.random.default_rng(seed).normal(0.0, noise, SHAPE)


def with_tape(img: np.ndarray, u0: float, u1: float, width_px: float,
              tape: float = 40.0) -> np.ndarray:
    """Draw a straight tape from (u0, top) to (u1, bottom), anti-aliased (4x supersampled)."""
    h, w = img.shape
    canvas = np.zeros((4 * h, 4 * w), np.uint8)
    pts = np.array([[u0, -50.0], [u1, h + 50.0]]) * 4
    cv2.line(canvas, tuple(int(v) for v in pts[0]), tuple(int(v) for v in pts[1]), 255,
             max(int(round(4 * width_px)), 1))
    cover = cv2.resize(canvas.astype(np.float32) / 255, (w, h), interpolation=cv2.INTER_AREA)
    return img + cover * (tape - img)


def wedge() -> np.ndarray:
    """Return the valid floor of a forward camera's view: wide far away, narrow near."""
    h, w = SHAPE
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    return np.abs(u - (w - 1) / 2) <= 0.6 * (h - v) + 20


def tilted_view(img: np.ndarray, valid: np.ndarray) -> FloorView:
    """Return the view with every row's off-floor pixels repeating its nearest floor pixel."""
    out = np.clip(img, 0, 255).astype(np.uint8)
    for v in range(out.shape[0]):
        cols = np.flatnonzero(valid[v])
        out[v, :cols[0]] = out[v, cols[0]]
        out[v, cols[-1] + 1:] = out[v, cols[-1]]
    h, w = SHAPE
    return FloorView(out, valid, MPX, ((h - 1) / 2 * MPX, (w - 1) / 2 * MPX))


def spots_on_the_view_edge(img: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Put dark spots where the floor meets the view's edge (repeated into streaks)."""
    img = img.copy()
    for v in (150, 260, 330):
        u = int(np.flatnonzero(valid[v])[0])
        img[v - 5:v + 5, u:u + 4] = 60.0
    return img


def on_valid(curve, view: FloorView) -> float:
    """Return the fraction of a found curve's points on the view's valid floor."""
    uv = np.rint(view.to_pixels(curve.points_m)).astype(int)
    h, w = view.valid.shape
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    return float(np.mean(inside & view.valid[np.clip(uv[:, 1], 0, h - 1),
                                             np.clip(uv[:, 0], 0, w - 1)]))


def test_the_view_edge_streaks_are_no_tape_and_rejected_as_off_view():
    valid = wedge()
    view = tilted_view(spots_on_the_view_edge(floor(), valid), valid)
    curve, _, why = find_tape(view, TapePrior(), None)
    assert curve is None, why
    blind = dataclasses.replace(TUNING, reject_off_view=False)
    streaks = [c for c, rejected in all_candidates(view, TapePrior(), blind)
               if not rejected and on_valid(c, view) < 0.5]
    assert streaks       # without the rejector the streaks are candidates like any line
    assert not [c for c, rejected in all_candidates(view, TapePrior(), TUNING)
                if not rejected and on_valid(c, view) < TUNING.min_on_view]


def test_a_tape_on_the_floor_of_a_tilted_view_passes_beside_the_streaks():
    valid = wedge()
    img = with_tape(spots_on_the_view_edge(floor(), valid), 330.0, 320.0, 12.0)
    view = tilted_view(img, valid)
    curve, _, why = find_tape(view, TapePrior(), None)
    assert curve is not None, why
    uv = view.to_pixels(curve.points_m)
    truth_u = 330.0 + (uv[:, 1] + 50.0) / (SHAPE[0] + 100.0) * (320.0 - 330.0)
    assert np.abs(uv[:, 0] - truth_u).max() < 2.0
    assert abs(curve.width_m / MPX - 12.0) < 2.0


def smooth_bump(img: np.ndarray, u0: float, width_px: float, peak: float) -> np.ndarray:
    """Add a vertical Gaussian ridge (a light streak, a penumbra) as wide as a bar's area."""
    sigma = width_px / np.sqrt(2 * np.pi)      # the same area under it as a bar of width_px
    u = np.arange(img.shape[1])
    return img + peak * np.exp(-0.5 * ((u - u0) / sigma) ** 2)[None, :]


def test_a_smooth_bump_has_no_flat_top_and_a_bar_does():
    flat = FEATURES.index('flat_top')
    everything = dataclasses.replace(TUNING, accept=0.0)
    bar, _, _ = find_tape(tilted_view(with_tape(floor(), 320.0, 320.0, 20.0, tape=230.0),
                                      np.ones(SHAPE, bool)), TapePrior(), None, everything)
    bump, _, _ = find_tape(tilted_view(smooth_bump(floor(), 320.0, 20.0, 60.0),
                                       np.ones(SHAPE, bool)), TapePrior(), None, everything)
    assert bar is not None and bump is not None
    assert bar.evidence[flat] > 0.85 and bump.evidence[flat] < 0.75
    assert bar.confidence >= TUNING.accept and bump.confidence < bar.confidence
