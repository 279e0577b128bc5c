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
The reported line's calibration: the finder's score recalibrated per mount, fitted on dumps.

The fit is checked on rows drawn from a known model (a tilted frame's lines right less often
than its score says); the detector's report on a drawn downward frame.
"""

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from visionpf_ros.core.vision.tape import fit_confidence, TUNING
from visionpf_ros.core.vision.tape.evidence import (FEATURES, load_model, load_reported, MOUNTS,
                                                    REPORTED_TERMS, reported_confidence,
                                                    reported_model, sigma_ratio)

FIT = Path(fit_confidence.__file__)
SHIPPED = FIT.with_name('confidence.json')


def test_a_model_file_without_the_reported_calibration_leaves_the_score_as_it_is(tmp_path):
    data = json.loads(SHIPPED.read_text())
    data.pop('reported', None)
    old = tmp_path / 'old.json'
    old.write_text(json.dumps(data))
    model = load_reported(old)
    for score in (0.05, 0.5, 0.8, 0.97):
        for virtual in (False, True):
            assert math.isclose(reported_confidence(score, 0.01, virtual, model, TUNING), score)


def test_the_shipped_calibration_keeps_every_gate_decision_of_the_finder():
    model = reported_model(TUNING.confidence_file)
    scores = np.linspace(0.005, 0.995, 100)        # (0.5 itself is on the gate)
    for virtual in (False, True):
        for sigma in (1e-4, 0.01, 0.1, 1.0):
            p = np.array([reported_confidence(s, sigma, virtual, model, TUNING) for s in scores])
            assert np.all(np.diff(p) > 0)                       # the finder's order is kept
            assert np.array_equal(p >= TUNING.accept, scores >= TUNING.accept)


def test_a_line_whose_features_are_uncertain_is_brought_towards_the_gate():
    # the same score, the features' theta sigma from a clear line's to an extrapolated one's
    model = reported_model(TUNING.confidence_file)
    for virtual in (False, True):
        for score in (0.2, 0.7, 0.95):
            p = [reported_confidence(score, math.radians(deg), virtual, model, TUNING)
                 for deg in (0.05, 0.3, 1.0, 3.0, 10.0)]
            distance = np.abs(np.array(p) - TUNING.accept)
            assert np.all(np.diff(distance) < 0), (virtual, score, p)


def reported_rows(path: Path, scale: dict, count: int, seed: int, slope: dict | None = None,
                  sigma_deg: tuple[float, float] = (0.2, 0.2)) -> None:
    """
    Write a dump whose hits follow logit(p) = (scale + slope x ratio) logit(score), per mount.

    ``ratio`` is the row's sigma_ratio, its theta sigma drawn log-uniform in ``sigma_deg``.
    """
    rng = np.random.default_rng(seed)
    weights, bias = load_model(SHIPPED)
    slope = slope or {'downward': 0.0, 'tilted': 0.0}
    with open(path, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['method', 'frame', 'mode', 'tape', 'kind', 'hit', 'far', 'confidence',
                         *FEATURES, 'set', 'groups', 'sigma_theta_deg'])
        for i in range(count):
            mode = ('downward', 'tilted')[(i // 2) % 2]
            x = np.zeros(len(FEATURES))
            x[0] = (rng.normal(0.0, 2.0) - bias) / weights[0]   # a logit of spread 2
            z = float(x @ weights + bias)
            sigma = math.exp(rng.uniform(*np.log(sigma_deg)))
            tolerance = TUNING.right_theta_deg if mode == 'downward' else \
                TUNING.right_theta_virtual_deg
            ratio = sigma_ratio(math.radians(sigma), math.radians(tolerance), TUNING)
            p = 1.0 / (1.0 + math.exp(-(scale[mode] + slope[mode] * ratio) * z))
            hit = rng.random() < p
            writer.writerow(['fit', i, mode, 1, 'reported', int(hit), int(not hit), '0.5', *x,
                             'synthetic', 'all', f'{sigma:.6g}'])


def test_the_fit_recovers_each_mount_s_scale_and_its_slope_and_keeps_the_evidence_weights(
        tmp_path):
    reported_rows(tmp_path / 'dump.csv', {'downward': 1.5, 'tilted': 0.5}, 8000, seed=2,
                  slope={'downward': -0.3, 'tilted': -0.1}, sigma_deg=(0.05, 8.0))
    out = tmp_path / 'confidence.json'
    shutil.copy(SHIPPED, out)
    run = subprocess.run([sys.executable, str(FIT), str(tmp_path / 'dump.csv'), '--out',
                          str(out), '--reported-only'], capture_output=True, text=True,
                         check=True)
    assert 'held out' in run.stdout
    data = json.loads(out.read_text())
    assert data['weights'] == json.loads(SHIPPED.read_text())['weights']
    model = load_reported(out)
    score, sigma, bias, score_sigma = (REPORTED_TERMS.index(n) for n in (
        'score', 'sigma', 'bias', 'score_sigma'))
    assert abs(model[MOUNTS[0]][score] - 1.5) < 0.15 and abs(model[MOUNTS[1]][score] - 0.5) < 0.1
    assert abs(model[MOUNTS[0]][score_sigma] + 0.3) < 0.08
    assert abs(model[MOUNTS[1]][score_sigma] + 0.1) < 0.05
    for m in MOUNTS:   # the terms left out stay 0: through the gate
        assert model[m][sigma] == model[m][bias] == 0.0
    assert data['reported_fitted_on'] == 'dump.csv'


def test_a_fit_that_would_reverse_the_finders_order_writes_nothing(tmp_path):
    # hits less likely the higher the score once the sigma is large: refused, the model kept
    reported_rows(tmp_path / 'dump.csv', {'downward': 1.0, 'tilted': 1.0}, 4000, seed=4,
                  slope={'downward': -2.0, 'tilted': 0.0}, sigma_deg=(0.05, 8.0))
    out = tmp_path / 'confidence.json'
    shutil.copy(SHIPPED, out)
    run = subprocess.run([sys.executable, str(FIT), str(tmp_path / 'dump.csv'), '--out',
                          str(out), '--reported-only'], capture_output=True, text=True)
    assert run.returncode == 2 and 'Traceback' not in run.stderr
    assert 'reverse' in run.stderr and len(run.stderr.strip().splitlines()) == 1
    assert out.read_text() == SHIPPED.read_text()


def test_an_unknown_mount_or_term_is_refused_with_one_line(tmp_path):
    reported_rows(tmp_path / 'dump.csv', {'downward': 1.0, 'tilted': 1.0}, 50, seed=3)
    out = tmp_path / 'confidence.json'
    shutil.copy(SHIPPED, out)
    for bad in ('sideways=score', 'virtual=score+slope'):
        run = subprocess.run([sys.executable, str(FIT), str(tmp_path / 'dump.csv'), '--out',
                              str(out), '--reported-only', '--terms', bad],
                             capture_output=True, text=True)
        assert run.returncode == 2 and 'Traceback' not in run.stderr
        assert len(run.stderr.strip().splitlines()) == 1 and bad in run.stderr
    assert out.read_text() == SHIPPED.read_text()
