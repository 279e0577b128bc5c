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

"""The miss triage names the finder stage that loses a drawn tape (bench/triage_misses.py)."""

import dataclasses

import cv2
import numpy as np

from bench.triage_misses import path_in_view, probe
from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING

MPX = 0.002                  # [m] per view pixel
SHAPE = (240, 320)
WIDTH_M = 0.03               # a 3 cm tape: 15 view pixels
ORIGIN = ((SHAPE[0] - 1) / 2 * MPX, (SHAPE[1] - 1) / 2 * MPX)


def view_with(tape_grey: float | None, seed: int = 0) -> FloorView:
    """Return a textured light floor with a dark straight tape across it (None: no tape)."""
    rng = np.random.default_rng(seed)
    h, w = SHAPE
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, (h, w)), (0, 0), 2.0)
    img = 170.0 + 6.0 * texture / texture.std()
    if tape_grey is not None:
        canvas = np.zeros((4 * h, 4 * w), np.uint8)
        cv2.line(canvas, (4 * 140, -200), (4 * 190, 4 * h + 200), 255,
                 int(round(4 * WIDTH_M / MPX)))
        cover = cv2.resize(canvas.astype(np.float32) / 255, (w, h), interpolation=cv2.INTER_AREA)
        img = img + cover * (tape_grey - img)
    return FloorView(np.clip(img, 0, 255).astype(np.uint8), np.ones(SHAPE, bool), MPX, ORIGIN)


def true_path(view: FloorView):
    """Return the drawn tape's centreline where the view sees it (the triage's Path_)."""
    v = np.linspace(-50.0, SHAPE[0] + 50.0, 200)
    uv = np.column_stack((140.0 + 50.0 * (v + 50.0) / (SHAPE[0] + 100.0), v))
    return path_in_view(view, view.to_floor(uv), WIDTH_M)


def elsewhere(view: FloorView):
    """Return a path across the view where nothing is drawn."""
    u = np.linspace(-20.0, SHAPE[1] + 20.0, 200)
    return path_in_view(view, view.to_floor(np.column_stack((u, 0.3 * SHAPE[0] + 0 * u))),
                        WIDTH_M)


def test_a_clear_tape_is_found_on_its_path():
    view = view_with(60.0)
    stage, info = probe(view, TapePrior(WIDTH_M), TUNING, true_path(view))
    assert stage == "found"
    assert info["path_conf"] >= TUNING.accept
    assert abs(info["path_width_px"] - WIDTH_M / MPX) < 0.3 * WIDTH_M / MPX


def test_the_same_tape_under_a_higher_gate_is_gated():
    view = view_with(60.0)
    strict = dataclasses.replace(TUNING, accept=0.9999)
    stage, info = probe(view, TapePrior(WIDTH_M), strict, true_path(view))
    assert stage == "gated"
    assert info["path_conf"] < strict.accept


def test_a_path_with_no_tape_drawn_on_it_has_no_ridge():
    view = view_with(60.0)
    stage, _ = probe(view, TapePrior(WIDTH_M), TUNING, elsewhere(view))
    assert stage == "no ridge"
    stage, _ = probe(view_with(None), TapePrior(WIDTH_M), TUNING, true_path(view))
    assert stage == "no ridge"


def test_a_tape_a_rejector_drops_is_ranked_out_by_that_rejector_s_name():
    view = view_with(60.0)
    # a told mount's metric view where nothing wider than 1 cm may be a tape
    narrow = dataclasses.replace(TUNING, max_tape_width_m=0.01)
    stage, _ = probe(view, TapePrior(WIDTH_M, scale_known=True), narrow, true_path(view))
    assert stage == "ranked out: wide"


def test_a_ridge_off_the_path_is_not_on_it():
    view = view_with(60.0)
    path = true_path(view)
    shifted = path.points + np.array([4.0 * path.width_px, 0.0])
    assert path.along(path.points, 0, path.width_px) > 0.8 * len(path.points) * path.step_px
    assert path.along(shifted, 0, path.width_px) == 0.0
    assert path.along(path.points, 0, 4.0 * path.width_px) == 0.0    # not the tape's width
