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

"""Fit the tape finder's confidence model (``confidence.json``) to labelled candidates.

    python visionpf_ros/core/vision/tape/fit_confidence.py candidates.csv [--out FILE]

The CSV (``bench/bench_tape.py --candidates``) has a row per candidate of every frame: one
column per evidence feature (``evidence.FEATURES``), ``tape`` (1 when the candidate lies on the
tape), ``hit`` (1 when it is within the benchmark's tolerance), ``frame`` and ``rejected`` (the
rejector's name, empty for none). Two logistic fits, composed into one logistic model:
the candidate's being the tape, from all candidates not rejected (this ranks them); then, on
the best candidate of each frame (what the finder reports), the probability of a hit given
that first model's logit (Platt scaling: this calibrates it). Prints the expected
calibration error of the reported candidates.
"""

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[4]))
from visionpf_ros.core.vision.tape.evidence import FEATURES  # noqa: E402

PENALTY = 1e-2      # ridge on the weights (not the bias), per row
BINS = 10


def fit(x: np.ndarray, y: np.ndarray, penalty: float = PENALTY, steps: int = 50):
    """Return (weights, bias) of the logistic model of y given x (Newton's method)."""
    a = np.column_stack((x, np.ones(len(x))))
    beta = np.zeros(a.shape[1])
    reg = np.full(a.shape[1], penalty * len(x))
    reg[-1] = 0.0
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-(a @ beta)))
        grad = a.T @ (p - y) + reg * beta
        hess = (a * (p * (1 - p))[:, None]).T @ a + np.diag(reg) + 1e-9 * np.eye(len(beta))
        step = np.linalg.solve(hess, grad)
        beta -= step
        if np.abs(step).max() < 1e-8:
            break
    return beta[:-1], float(beta[-1])


def calibration_error(p: np.ndarray, y: np.ndarray, bins: int = BINS) -> float:
    """Return the expected calibration error of probabilities ``p`` against outcomes ``y``."""
    idx = np.minimum((p * bins).astype(int), bins - 1)
    err = 0.0
    for b in range(bins):
        sel = idx == b
        if sel.any():
            err += sel.mean() * abs(p[sel].mean() - y[sel].mean())
    return float(err)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('csv')
    ap.add_argument('--out', default=str(Path(__file__).with_name('confidence.json')))
    a = ap.parse_args()
    with open(a.csv, newline='') as f:
        rows = [r for r in csv.DictReader(f) if not r.get('rejected')]
    need = FEATURES + ('tape', 'hit', 'frame')
    if not rows or any(name not in rows[0] for name in need):
        print(f'fit_confidence: {a.csv} needs the columns {need}', file=sys.stderr)
        return 2
    x = np.array([[float(r[n]) for n in FEATURES] for r in rows])
    tape = np.array([float(r['tape']) for r in rows])
    hit = np.array([float(r['hit']) for r in rows])
    frame = np.array([int(r['frame']) for r in rows])
    weights, bias = fit(x, tape)
    z = x @ weights + bias
    best = np.array([i for f in np.unique(frame) for i in [np.flatnonzero(frame == f)]
                     for i in [i[np.argmax(z[i])]]])
    (scale,), shift = fit(z[best, None], hit[best], penalty=0.0)
    weights, bias = weights * scale, bias * scale + shift
    p = 1.0 / (1.0 + np.exp(-(x[best] @ weights + bias)))
    ece = calibration_error(p, hit[best])
    Path(a.out).write_text(json.dumps({
        'features': list(FEATURES), 'weights': [round(float(w), 4) for w in weights],
        'bias': round(bias, 4), 'candidates': len(rows), 'frames': len(best),
        'ece': round(ece, 4), 'fitted_on': Path(a.csv).name}, indent=2) + '\n')
    print(f'{len(rows)} candidates, {len(best)} frames, {int(hit[best].sum())} hits; '
          f'expected calibration error of the best {ece:.3f}; wrote {a.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
