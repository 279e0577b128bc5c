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
Fit the tape finder's confidence model (``confidence.json``) to labelled candidates.

    python visionpf_ros/core/vision/tape/fit_confidence.py FILE.csv [FILE.csv ...] [--out FILE]

Two kinds of CSV. ``bench/bench_tape.py --candidates``: a row per candidate of every frame, one
column per evidence feature (``evidence.FEATURES``), ``tape`` (1 when the candidate lies on the
tape), ``hit`` (1 when it is within the benchmark's tolerance), ``frame`` and ``rejected`` (the
rejector's name, empty for none). ``bench/bench_detector_floors.py --dump-evidence``: a row per
reported line (``kind``, ``mode``, ``hit``, ``far`` and the evidence after ``confidence``); run
it with ``min_confidence:=0.0`` so that every frame's best candidate is reported, on every dev
set; several dumps of the same frames (made with successive models) add the other candidates
they reported. Two logistic fits, composed into one logistic model: the candidate's being the
tape (bench_tape) or a hit (the floors dumps), from all candidates not rejected (this ranks
them); then, on the best candidate of each frame (what the finder reports), the probability of
a hit given that first model's logit (Platt scaling: this calibrates it). Prints the reliability
table and the expected calibration error of the reported candidates per camera mode, and for a
few acceptance thresholds the share of frames with a hit and with a false line.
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


def read(path: str) -> dict | None:
    """Return one CSV's rows as arrays (x, tape, hit, false, key, mode), None if unknown."""
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    if not rows:
        return None
    head, body = rows[0], rows[1:]
    if head[:1] == ['method'] and 'confidence' in head:   # the floors bench's dump
        at = head.index('confidence') + 1
        body = [r for r in body if len(r) >= at + len(FEATURES)]
        x = [[float(v) for v in r[at:at + len(FEATURES)]] for r in body]
        hit = [float(r[head.index('hit')]) for r in body]
        false = [float(r[head.index('far')]) if 'far' in head else 0.0 for r in body]
        # a frame is (set, method, index): dumps of the same set add candidates to its frames
        key = [f'{r[-1] if head[-1] == "set" else path}:{r[0]}:{r[head.index("frame")]}'
               for r in body]
        mode = [r[head.index('mode')] for r in body]
        tape = hit
    elif all(n in head for n in FEATURES + ('tape', 'hit', 'frame')):
        col = {n: head.index(n) for n in head}
        body = [r for r in body if not r[col['rejected']]] if 'rejected' in col else body
        x = [[float(r[col[n]]) for n in FEATURES] for r in body]
        tape = [float(r[col['tape']]) for r in body]
        hit = [float(r[col['hit']]) for r in body]
        false = [0.0] * len(body)
        key = [f'{path}:{r[col["frame"]]}' for r in body]
        mode = ['downward'] * len(body)
    else:
        return None
    return dict(x=np.array(x, float).reshape(-1, len(FEATURES)), tape=np.array(tape, float),
                hit=np.array(hit, float), false=np.array(false, float), key=np.array(key),
                mode=np.array(mode))


def reliability(p: np.ndarray, y: np.ndarray, bins: int = BINS) -> list[str]:
    """Return the reliability table's lines: per confidence bin, count, mean and hit rate."""
    idx = np.minimum((p * bins).astype(int), bins - 1)
    out = ['| confidence | lines | mean confidence | hit rate |', '|---|---|---|---|']
    for b in range(bins):
        sel = idx == b
        if sel.any():
            out.append(f'| {b / bins:.1f}-{(b + 1) / bins:.1f} | {sel.sum()} | '
                       f'{p[sel].mean():.2f} | {100 * y[sel].mean():.0f} % |')
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('csv', nargs='+')
    ap.add_argument('--out', default=str(Path(__file__).with_name('confidence.json')))
    a = ap.parse_args()
    parts = [read(path) for path in a.csv]
    if not all(parts) or not all(len(d['x']) for d in parts):
        need = FEATURES + ('tape', 'hit', 'frame')
        print(f'fit_confidence: {", ".join(a.csv)}: each needs the columns {need} (bench_tape) '
              'or method, frame, mode, hit, far, confidence, evidence (the floors dump)',
              file=sys.stderr)
        return 2
    d = {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}
    # the same candidate reported by several dumps counts once
    _, first = np.unique(np.column_stack((d['key'], np.round(d['x'], 4).astype(str))), axis=0,
                         return_index=True)
    d = {k: v[np.sort(first)] for k, v in d.items()}
    x = d['x']
    weights, bias = fit(x, d['tape'])
    z = x @ weights + bias
    best = np.array([i[np.argmax(z[i])] for i in
                     (np.flatnonzero(d['key'] == k) for k in np.unique(d['key']))])
    (scale,), shift = fit(z[best, None], d['hit'][best], penalty=0.0)
    weights, bias = weights * scale, bias * scale + shift
    p = 1.0 / (1.0 + np.exp(-(x[best] @ weights + bias)))
    hit, false, mode = d['hit'][best], d['false'][best], d['mode'][best]
    ece = calibration_error(p, hit)
    per_mode = {m: calibration_error(p[mode == m], hit[mode == m]) for m in np.unique(mode)}
    for m in per_mode:
        sel = mode == m
        print(f'\n{m}: {sel.sum()} frames, expected calibration error {per_mode[m]:.3f}\n')
        print('\n'.join(reliability(p[sel], hit[sel])))
        print('\n| accept | hit % | false % |\n|---|---|---|')
        for accept in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9):
            ok = sel & (np.r_[p] >= accept)
            print(f'| {accept:.1f} | {100 * hit[ok].sum() / sel.sum():.1f} | '
                  f'{100 * false[ok].sum() / sel.sum():.1f} |')
    Path(a.out).write_text(json.dumps({
        'features': list(FEATURES), 'weights': [round(float(w), 4) for w in weights],
        'bias': round(bias, 4), 'candidates': len(x), 'frames': len(best),
        'ece': round(ece, 4), 'ece_per_mode': {m: round(e, 4) for m, e in per_mode.items()},
        'fitted_on': ', '.join(Path(path).name for path in a.csv)}, indent=2) + '\n')
    print(f'\n{len(x)} candidates, {len(best)} frames, {int(hit.sum())} hits; '
          f'expected calibration error of the best {ece:.3f}; wrote {a.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
