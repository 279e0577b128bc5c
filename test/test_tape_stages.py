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

"""The tape finder's stages by what they do: channels, ridge response, candidates, fit, evidence.

Also the rejectors of floor structure (each shown rejecting, and with its flag off, not) and
the calibration file and the script that fits it.
"""

import csv
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING, find_tape
from visionpf_ros.core.vision.tape import fit_confidence
from visionpf_ros.core.vision.tape.curve import fit_centreline
from visionpf_ros.core.vision.tape.evidence import FEATURES, floor_structure, load_model
from visionpf_ros.core.vision.tape.ridges import (channel_image, channel_order, DARK, LIGHT,
                                                  level_sigma, merge_collinear, Pyramid,
                                                  ridge_components, ridge_points,
                                                  ridge_response)

MPX = 0.002
TAPE_DIR = Path(__file__).resolve().parents[1] / 'visionpf_ros' / 'core' / 'vision' / 'tape'


def vertical_bars(centres, width, shape=(480, 640), floor=170.0, tape=40.0, noise=2.0,
                  seed=0):
    """Return a grey image with vertical bars of ``width`` px at the column ``centres``."""
    h, w = shape
    u = np.arange(w, dtype=float)[None, :]
    cover = np.zeros((1, w))
    for c in centres:
        cover = np.maximum(cover, np.clip(0.5 + width / 2 - np.abs(u - c), 0, 1))
    img = floor + cover * (tape - floor) + np.random.default_rng(seed).normal(0, noise, (h, w))
    return np.clip(img, 0, 255).astype(np.uint8)


def view_of(image):
    h, w = image.shape[:2]
    return FloorView(image, np.ones((h, w), bool), MPX, ((h - 1) / 2 * MPX, (w - 1) / 2 * MPX))


def test_channels_are_searched_with_the_preferred_one_first():
    grey = np.zeros((4, 4), np.uint8)
    bgr = np.zeros((4, 4, 3), np.uint8)
    bgr[..., 2] = 200
    assert channel_order(grey, 'red') == ['gray']
    assert channel_order(bgr, 'auto')[0] == 'gray'
    assert channel_order(bgr, 'red')[0] == 'red' and len(channel_order(bgr, 'red')) == 4
    assert channel_image(bgr, 'red').max() == 200 and channel_image(bgr, 'blue').max() == 0


def test_the_response_peaks_at_the_scale_of_the_width_with_the_same_height_for_any_width():
    peaks = {}
    for width in (4.0, 16.0, 64.0):
        pyr = Pyramid(vertical_bars([320], width, noise=0.0).astype(np.float32))
        per_level = [ridge_response(pyr[lv], lv, TUNING.sigma_px).strength[
            pyr[lv].shape[0] // 2, int(round(320 / 2 ** lv))] for lv in range(6)]
        best = int(np.argmax(per_level))
        assert 2 * level_sigma(best, TUNING.sigma_px) * 2 ** best == pytest.approx(width,
                                                                                rel=0.5)
        peaks[width] = max(per_level)
    contrast = 130.0
    for value in peaks.values():       # 0.48 of the contrast, less at most 15 % between levels
        assert 0.35 * contrast < value < 0.5 * contrast


def test_ridge_points_are_one_thin_line_on_the_bar_and_its_polarity_only():
    img = vertical_bars([300.5], 6.0).astype(np.float32)
    resp = ridge_response(img, 0, 2.0)
    mask = ridge_points(resp, DARK, TUNING.ridge_noise_k, TUNING.ridge_min_response)
    vs, us = np.nonzero(mask[5:-5])
    assert len(vs) > 400
    assert np.all(np.abs(us - 300.5) <= 1.0)
    assert np.bincount(vs).max() <= 2
    light = np.nonzero(ridge_points(resp, LIGHT, TUNING.ridge_noise_k,
                                    TUNING.ridge_min_response))[1]
    assert np.all(np.abs(light - 300.5) >= 3.0)     # only the flanks curve the other way


def test_pieces_on_one_line_are_joined_and_a_parallel_neighbour_is_not():
    img = vertical_bars([200, 400], 6.0).astype(np.float32)
    img[200:260] = 170.0                             # an occlusion breaks both bars
    resp = ridge_response(img, 0, 2.0)
    mask = ridge_points(resp, DARK, TUNING.ridge_noise_k, TUNING.ridge_min_response)
    pieces = [r for r in ridge_components(mask, resp, DARK, 'gray', 4, 20)
              if np.ptp(r.points[:, 1]) > 100]
    assert len(pieces) == 4                          # each bar above and below the gap
    joined = merge_collinear(pieces, TUNING.merge_angle_deg, TUNING.merge_offset_widths)
    assert len(joined) == 2
    for r in joined:                                 # one bar each, across the gap
        assert np.ptp(r.points[:, 0]) <= 2 and r.points[:, 1].min() < 200 < 260 \
            < r.points[:, 1].max()


def test_the_robust_fit_ignores_outliers_and_bends_only_for_a_bend():
    rng = np.random.default_rng(0)
    s = np.linspace(0, 400, 300)
    line = np.column_stack((s, 0.5 * s + 10 + rng.normal(0, 0.3, len(s))))
    line[::4, 1] += rng.uniform(20, 60, len(line[::4]))     # a quarter are outliers
    fit = fit_centreline(line, np.ones(len(line)))
    pts, _ = fit.sample(20)
    assert np.abs(pts[:, 1] - (0.5 * pts[:, 0] + 10)).max() < 0.3
    a = np.linspace(0, 1.5, 200)
    arc = np.column_stack((300 * np.cos(a), 300 * np.sin(a))) + rng.normal(0, 0.3, (200, 2))
    fit = fit_centreline(arc, np.ones(len(arc)))
    pts, _ = fit.sample(30)
    assert np.abs(np.linalg.norm(pts, axis=1) - 300).max() < 2.5     # a cubic on 86 deg
    assert len(fit.coeffs) >= 3
    straight = fit_centreline(line[1::4], np.ones(len(line[1::4])))
    assert len(straight.coeffs) <= 2                          # no bend where there is none


def test_a_bar_has_both_edges_and_a_step_does_not():
    bar = vertical_bars([320], 20.0)
    step = np.where(np.arange(640)[None, :] < 320, 170, 40).astype(np.uint8).repeat(480, 0)
    found = find_tape(view_of(bar), TapePrior(), None)[0]
    assert found is not None and found.width_m / MPX == pytest.approx(20.0, rel=0.05)
    assert found.evidence[FEATURES.index('coverage')] > 0.9
    edge = find_tape(view_of(step), TapePrior(), None)
    assert edge[0] is None


def test_the_twin_rejector_removes_seams_and_is_named_and_flagged():
    seams = vertical_bars([100, 250, 400, 550], 5.0, floor=160, tape=90)
    curve, _, why = find_tape(view_of(seams), TapePrior(), None)
    assert curve is None and 'twin' in why
    off = dataclasses.replace(TUNING, reject_twins=False, reject_grid=False)
    assert find_tape(view_of(seams), TapePrior(), None, off)[0] is not None
    tape = vertical_bars([320], 24.0)                       # one tape beside no twin: kept
    assert find_tape(view_of(tape), TapePrior(), None)[0] is not None


def test_the_grid_rejector_removes_tile_grout():
    h, w = 480, 640
    img = np.full((h, w), 170.0)
    for c in (80, 240, 400, 560):
        img[:, c - 3:c + 3] = 100.0
    for r in (60, 220, 380):
        img[r - 3:r + 3, :] = 100.0
    img = np.clip(img + np.random.default_rng(2).normal(0, 2, img.shape), 0, 255)
    view = view_of(img.astype(np.uint8))
    directions = np.array([[0.0, 1.0], [0.0, 1.0], [1.0, 0.0]])
    centres = np.array([[80.0, 240.0], [240.0, 240.0], [320.0, 60.0]])
    names = floor_structure(directions, centres, np.full(3, 6.0), np.full(3, 70.0),
                            np.full(3, DARK), np.ones(3, bool), TUNING)
    assert list(names) == ['grid', 'grid', 'grid']
    assert find_tape(view, TapePrior(), None)[0] is None
    only_twins = dataclasses.replace(TUNING, reject_grid=False)
    names = floor_structure(directions, centres, np.full(3, 6.0), np.full(3, 70.0),
                            np.full(3, DARK), np.ones(3, bool), only_twins)
    assert list(names) == ['twin', 'twin', '']


def test_the_thin_rejector_removes_a_crack():
    crack = vertical_bars([320], 1.2, floor=170, tape=40)
    curve, _, why = find_tape(view_of(crack), TapePrior(), None)
    assert curve is None
    off = dataclasses.replace(TUNING, reject_thin=False)
    names = floor_structure(np.array([[0.0, 1.0]]), np.array([[320.0, 240.0]]),
                            np.array([1.5]), np.array([60.0]), np.array([DARK]),
                            np.ones(1, bool), off)
    assert list(names) == ['']
    names = floor_structure(np.array([[0.0, 1.0]]), np.array([[320.0, 240.0]]),
                            np.array([1.5]), np.array([60.0]), np.array([DARK]),
                            np.ones(1, bool), TUNING)
    assert list(names) == ['thin']


def test_the_calibration_file_is_loaded_and_a_wrong_one_is_named(tmp_path):
    weights, bias = load_model(TAPE_DIR / TUNING.confidence_file)
    assert len(weights) == len(FEATURES) and np.isfinite(bias)
    data = json.loads((TAPE_DIR / TUNING.confidence_file).read_text())
    assert data['ece'] <= 0.03 + 0.015           # the fit's own calibration, on the dev seed
    wrong = tmp_path / 'wrong.json'
    wrong.write_text(json.dumps({'features': ['a'], 'weights': [1.0], 'bias': 0.0}))
    with pytest.raises(ValueError, match='wrong.json'):
        load_model(wrong)


def test_the_fitting_script_recovers_a_known_model_and_writes_a_loadable_file(tmp_path):
    rng = np.random.default_rng(0)
    n = 4000
    x = rng.normal(0, 1, (n, len(FEATURES)))
    true_w = np.linspace(-1.5, 1.5, len(FEATURES))
    p = 1 / (1 + np.exp(-(x @ true_w + 0.3)))
    y = (rng.uniform(size=n) < p).astype(float)
    w, b = fit_confidence.fit(x, y, penalty=0.0)
    assert np.abs(w - true_w).max() < 0.25 and abs(b - 0.3) < 0.2
    assert fit_confidence.calibration_error(p, y) < 0.03
    path = tmp_path / 'candidates.csv'
    with open(path, 'w', newline='') as f:
        out = csv.writer(f)
        out.writerow(list(FEATURES) + ['tape', 'hit', 'frame', 'rejected'])
        for i in range(n):
            out.writerow(list(x[i]) + [int(y[i]), int(y[i]), i // 4, ''])
    model = tmp_path / 'model.json'
    done = subprocess.run([sys.executable, str(TAPE_DIR / 'fit_confidence.py'), str(path),
                           '--out', str(model)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert len(load_model(model)[0]) == len(FEATURES)
    bad = tmp_path / 'bad.csv'
    bad.write_text('a,b\n1,2\n')
    done = subprocess.run([sys.executable, str(TAPE_DIR / 'fit_confidence.py'), str(bad),
                           '--out', str(model)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and 'needs the columns' in done.stderr
    assert 'Traceback' not in done.stderr
