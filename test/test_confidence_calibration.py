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
The calibrated confidence: what its evidence measures, a stained floor below the gate, the fit.

Views are drawn here (a grey floor with noise and an anti-aliased tape); the fit is checked on
rows drawn from a known logistic model.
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

from visionpf_ros.core.vision.config import DetectorConfig
from visionpf_ros.core.vision.detector import width_told
from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING, find_tape
from visionpf_ros.core.vision.tape import fit_confidence
from visionpf_ros.core.vision.tape.evidence import FEATURES, load_model

MPX = 0.002
SHAPE = (480, 640)
EVERYTHING = dataclasses.replace(TUNING, accept=0.0)   # report the best candidate, however poor
FIT = Path(fit_confidence.__file__)


def view_of(img: np.ndarray) -> FloorView:
    h, w = SHAPE
    return FloorView(np.clip(img, 0, 255).astype(np.uint8), np.ones(SHAPE, bool), MPX,
                     ((h - 1) / 2 * MPX, (w - 1) / 2 * MPX))


def floor(noise: float = 3.0, seed: int = 0) -> np.ndarray:
    return 170.0 + np.random.default_rng(seed).normal(0.0, noise, SHAPE)


def draw(img: np.ndarray, points: np.ndarray, width_px: float, tape: float = 40.0) -> np.ndarray:
    """Draw a tape along a polyline of (u, v) points, anti-aliased (4x supersampled)."""
    h, w = img.shape
    canvas = np.zeros((4 * h, 4 * w), np.uint8)
    cv2.polylines(canvas, [np.rint(4 * points).astype(np.int32)], False, 255,
                  max(int(round(4 * width_px)), 1))
    cover = cv2.resize(canvas.astype(np.float32) / 255, (w, h), interpolation=cv2.INTER_AREA)
    return img + cover * (tape - img)


def straight(u: float = 320.0) -> np.ndarray:
    return np.array([[u, -50.0], [u, SHAPE[0] + 50.0]])


def test_how_much_wider_or_narrower_than_told_the_tape_is_is_measured():
    img = draw(floor(), straight(), 12.0)
    narrower, wider = FEATURES.index('narrower'), FEATURES.index('wider')
    agree, _, why = find_tape(view_of(img), TapePrior(12.0 * MPX), None)
    assert agree is not None, why
    untold, _, _ = find_tape(view_of(img), TapePrior(None), None)
    four_times, _, _ = find_tape(view_of(img), TapePrior(48.0 * MPX), None, EVERYTHING)
    quarter, _, _ = find_tape(view_of(img), TapePrior(3.0 * MPX), None, EVERYTHING)
    assert agree.evidence[narrower] < 0.15 and agree.evidence[wider] < 0.15
    assert untold.evidence[narrower] == untold.evidence[wider] == 0.0   # nothing expected
    assert abs(four_times.evidence[narrower] - np.log(4.0)) < 0.2
    assert abs(quarter.evidence[wider] - np.log(4.0)) < 0.2
    assert four_times.evidence[wider] == quarter.evidence[narrower] == 0.0


def test_a_default_width_orders_the_search_but_is_no_width_evidence():
    # The detector's 5 cm default is no measure of this tape: a tape 4x narrower than it is
    # found as before, with no width evidence against it (a told width gives log(4)).
    img = draw(floor(), straight(), 12.0)
    narrower, wider = FEATURES.index('narrower'), FEATURES.index('wider')
    told, _, _ = find_tape(view_of(img), TapePrior(48.0 * MPX), None, EVERYTHING)
    default, _, why = find_tape(view_of(img), TapePrior(48.0 * MPX, width_told=False), None,
                                EVERYTHING)
    assert default is not None, why
    assert abs(told.evidence[narrower] - np.log(4.0)) < 0.2
    assert default.evidence[narrower] == default.evidence[wider] == 0.0
    assert abs(default.width_m - 12.0 * MPX) < 1.5 * MPX
    assert np.allclose(default.points_m, told.points_m)          # the same search


def test_the_detector_tells_a_told_width_from_its_default():
    assert not width_told(DetectorConfig())
    assert width_told(DetectorConfig(tape_width_m=0.019))
    assert width_told(DetectorConfig(tape_width_px=12.0))


def test_how_far_the_reference_point_lies_beyond_the_seen_tape_is_measured():
    extrapolation = FEATURES.index('extrapolation')
    img = np.clip(draw(floor(), straight(), 12.0), 0, 255).astype(np.uint8)
    h, w = SHAPE
    centred = view_of(img)
    # a forward camera's view: the features' reference point (the floor's origin) lies 240 px
    # behind the view's near edge, half the seen tape's length
    behind = FloorView(img, np.ones(SHAPE, bool), MPX, ((h - 1 + 240) * MPX, (w - 1) / 2 * MPX))
    on, _, why = find_tape(centred, TapePrior(), None)
    assert on is not None, why
    off, _, why = find_tape(behind, TapePrior(), None, EVERYTHING)
    assert off is not None, why
    assert on.evidence[extrapolation] == 0.0
    assert abs(off.evidence[extrapolation] - 0.5) < 0.1


def test_how_much_shorter_than_the_view_a_curve_off_its_edge_is_is_measured():
    shortness = FEATURES.index('shortness')
    across, _, why = find_tape(view_of(draw(floor(), straight(), 12.0)), TapePrior(), None)
    assert across is not None, why
    dash = np.array([[320.0, 200.0], [320.0, 260.0]])       # 60 px of a 480 px chord
    short, _, why = find_tape(view_of(draw(floor(), dash, 12.0)), TapePrior(), None, EVERYTHING)
    assert short is not None, why
    # a tape coming into view at the bottom edge and ending 120 px in: its end, not a dash
    end = np.array([[320.0, SHAPE[0] + 50.0], [320.0, SHAPE[0] - 120.0]])
    ending, _, why = find_tape(view_of(draw(floor(), end, 12.0)), TapePrior(), None, EVERYTHING)
    assert ending is not None, why
    assert across.evidence[shortness] < 0.1
    # its log(chord / length) is ~1.0, counted about a third: the fit's first station lies
    # about a width inside the view
    assert ending.evidence[shortness] < 0.4
    assert abs(short.evidence[shortness] - np.log(480.0 / 60.0)) < 0.4


def quarter_arc(radius: float = 380.0) -> np.ndarray:
    """Return a quarter circle from the view's bottom edge to its right edge."""
    a = np.linspace(np.pi, 1.5 * np.pi, 400)
    centre = np.array([120.0 + radius, SHAPE[0] + 40.0])
    return centre + radius * np.column_stack((np.cos(a), np.sin(a)))


def wiggling(amplitude: float = 10.0, waves: float = 1.5) -> np.ndarray:
    """Return a ridge up the view that wiggles ``waves`` times side to side."""
    v = np.linspace(-20.0, SHAPE[0] + 20.0, 400)
    return np.column_stack((320.0 + amplitude * np.sin(2 * np.pi * waves * v / SHAPE[0]), v))


def test_a_bend_turns_not_beyond_its_bend_and_a_wiggle_is_counted_up_to_max_turning():
    turning = FEATURES.index('turning')
    line, _, why = find_tape(view_of(draw(floor(), straight(), 12.0)), TapePrior(), None)
    assert line is not None, why
    arc, _, why = find_tape(view_of(draw(floor(), quarter_arc(), 12.0)), TapePrior(), None,
                            EVERYTHING)
    assert arc is not None, why
    assert line.evidence[turning] < 0.05
    assert arc.evidence[turning] < 0.05       # most of a quarter turn in view: a bend, no wiggle
    wiggle, _, why = find_tape(view_of(draw(floor(), wiggling(), 12.0)), TapePrior(), None,
                               EVERYTHING)
    assert wiggle is not None, why
    assert 0.1 < wiggle.evidence[turning] <= TUNING.max_turning
    clipped = dataclasses.replace(EVERYTHING, max_turning=0.05)
    wiggle, _, _ = find_tape(view_of(draw(floor(), wiggling(), 12.0)), TapePrior(), None, clipped)
    assert wiggle.evidence[turning] == clipped.max_turning


def blotches(seed: int = 4) -> np.ndarray:
    """Return a floor of dark smooth stains and streaks (concrete, worn vinyl), no tape."""
    rng = np.random.default_rng(seed)
    low = cv2.resize(rng.normal(0.0, 1.0, (12, 16)), SHAPE[::-1], interpolation=cv2.INTER_CUBIC)
    streaks = cv2.GaussianBlur(rng.normal(0.0, 1.0, SHAPE), (0, 0), sigmaX=25.0, sigmaY=3.0)
    img = 150.0 + 25.0 * low + 600.0 * streaks + rng.normal(0.0, 3.0, SHAPE)
    return img


def test_a_floor_of_stains_without_tape_scores_below_the_gate():
    best, _, why = find_tape(view_of(blotches()), TapePrior(), None, EVERYTHING)
    assert best is not None, why     # the stains give candidates ...
    assert best.confidence < TUNING.accept            # ... that the gate does not pass
    taped, _, why = find_tape(view_of(draw(blotches(), straight(300.0), 14.0)), TapePrior(),
                              None)
    assert taped is not None, why    # the same floor with a tape: found
    assert taped.confidence > best.confidence + 0.3


def model_rows(path: Path, model: np.ndarray, bias: float, count: int, seed: int) -> None:
    """Write a dump of ``count`` frames whose hits follow a known logistic model."""
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 1.0, (count, len(FEATURES)))
    hit = rng.random(count) < 1.0 / (1.0 + np.exp(-(x @ model + bias)))
    with open(path, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['method', 'frame', 'mode', 'tape', 'kind', 'hit', 'far', 'confidence',
                         *FEATURES, 'set', 'groups'])
        for i in range(count):
            writer.writerow(['fit', i, 'downward', 1, 'reported', int(hit[i]), int(not hit[i]),
                             '0.5', *x[i], 'synthetic', 'all'])


def test_the_fit_recovers_a_known_model_and_calibrates_held_out_frames(tmp_path):
    truth = np.linspace(-1.0, 1.0, len(FEATURES))
    model_rows(tmp_path / 'dump.csv', truth, 0.5, 6000, seed=1)
    out = tmp_path / 'confidence.json'
    run = subprocess.run([sys.executable, str(FIT), str(tmp_path / 'dump.csv'), '--out',
                          str(out)], capture_output=True, text=True, check=True)
    assert 'held out' in run.stdout
    weights, bias = load_model(out)
    assert np.abs(weights - truth).max() < 0.15 and abs(bias - 0.5) < 0.15
    data = json.loads(out.read_text())
    assert data['ece'] < 0.03 and data['frames'] == 6000


def test_a_dump_without_the_features_is_refused_with_one_line(tmp_path):
    bad = tmp_path / 'old.csv'
    bad.write_text('method,frame,mode,hit,far,confidence,e0,e1\nfit,0,downward,1,0,0.5,1,2\n')
    run = subprocess.run([sys.executable, str(FIT), str(bad), '--out', str(tmp_path / 'x')],
                         capture_output=True, text=True)
    assert run.returncode == 2 and 'Traceback' not in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and 'old.csv' in run.stderr
    assert not (tmp_path / 'x').exists()


def test_the_shipped_model_names_the_finder_s_features():
    data = json.loads((FIT.parent / 'confidence.json').read_text())
    assert tuple(data['features']) == FEATURES
    load_model(FIT.parent / 'confidence.json')        # loads, or raises naming the mismatch
    with pytest.raises(ValueError, match='features'):
        other = dict(data, features=data['features'][::-1])
        path = Path(pytest.importorskip('tempfile').mkdtemp()) / 'other.json'
        path.write_text(json.dumps(other))
        load_model(path)
