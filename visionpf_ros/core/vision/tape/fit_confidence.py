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
Fit the tape finder's confidence model (``confidence.json``) to labelled lines.

    python visionpf_ros/core/vision/tape/fit_confidence.py FILE.csv [FILE.csv ...] [--out FILE]
        [--check-only] [--drop FEATURE,...]

``--drop`` holds the named features' weights at 0 (they are left out of the fit; the model
keeps every feature's column). The whole calibration on the dev seeds is one command,
``bench/calibrate_confidence.py`` (it dumps every dev set with ``min_confidence`` 0, then runs
this fit on the dumps); re-run it whenever a stage of the finder changes.

Two kinds of CSV. ``bench/bench_tape.py --candidates``: a row per candidate of every frame, one
column per evidence feature (``evidence.FEATURES``), ``tape`` (1 when the candidate lies on the
tape), ``hit`` (1 when it is within the benchmark's tolerance), ``frame`` and ``rejected`` (the
rejector's name, empty for none). ``--dump-evidence`` of ``bench/bench_detector_floors.py`` and
``bench/bench_detector_node.py``: a row per reported line (``method``, ``frame``, ``mode``,
``hit``, ``far``, ``confidence``, one column per feature, ``set``); run with ``min_confidence``
0 so that every frame's best candidate is reported; several dumps of the same frames (made with
successive models) add the other candidates they reported.

Two logistic fits, composed into one logistic model: the candidate's being the tape (bench_tape)
or a hit (the dumps), from all candidates not rejected (this ranks them); then, on the best
candidate of each frame (what the finder reports), the probability of a hit given that first
model's logit (Platt scaling: this calibrates it). The fit is checked honestly first: fitted on
the even frame indices, its expected calibration error is reported on the odd ones, per set and
camera mode, over all best candidates and over the lines the shipped gate (0.5) reports, beside
the ECE a perfectly calibrated model would measure on those lines (outcomes drawn from its own
probabilities: the noise floor of a small set); then the model written is fitted on all
frames. Prints the reliability table per camera mode and, for a few acceptance thresholds, the
share of frames with a hit and with a false line.
"""

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[4]))
from visionpf_ros.core.vision.tape.evidence import (  # noqa: E402
    FEATURES, load_reported, MOUNTS, REPORTED_TERMS, sigma_ratio)
from visionpf_ros.core.vision.tape.view import TUNING  # noqa: E402

PENALTY = 1e-2      # ridge on the weights (not the bias), per row
BINS = 10
GATE = 0.5          # the shipped min_confidence: the lines the benchmarks' ECE is over


def fit(x: np.ndarray, y: np.ndarray, penalty: float = PENALTY, steps: int = 50,
        bias: bool = True):
    """Return (weights, bias) of the logistic model of y given x (Newton's method)."""
    a = np.column_stack((x, np.ones(len(x)) if bias else np.zeros(len(x))))
    beta = np.zeros(a.shape[1])
    reg = np.full(a.shape[1], penalty * len(x))
    reg[-1] = 0.0 if bias else 1.0
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-np.clip(a @ beta, -50, 50)))
        grad = a.T @ (p - y) + reg * beta
        hess = (a * (p * (1 - p))[:, None]).T @ a + np.diag(reg) + 1e-9 * np.eye(len(beta))
        step = np.linalg.solve(hess, grad)
        beta -= step
        if np.abs(step).max() < 1e-8:
            break
    return beta[:-1], float(beta[-1])


def calibration_error(p: np.ndarray, y: np.ndarray, bins: int = BINS) -> float:
    """Return the expected calibration error of probabilities ``p`` against outcomes ``y``."""
    if not len(p):
        return float('nan')
    idx = np.minimum((p * bins).astype(int), bins - 1)
    err = 0.0
    for b in range(bins):
        sel = idx == b
        if sel.any():
            err += sel.mean() * abs(p[sel].mean() - y[sel].mean())
    return float(err)


def read(path: str) -> dict | None:
    """Return one CSV's rows as arrays (x, tape, hit, false, key, mode, set, frame, sigma)."""
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    if not rows:
        return None
    head, body = rows[0], rows[1:]
    col = {n: i for i, n in enumerate(head)}
    if head[:1] == ['method'] and all(n in col for n in FEATURES):   # a bench's dump
        body = [r for r in body if len(r) == len(head)]
        x = [[float(r[col[n]]) for n in FEATURES] for r in body]
        hit = [float(r[col['hit']]) for r in body]
        false = [float(r[col['far']]) for r in body]
        name = [r[col['set']] if 'set' in col else Path(path).stem for r in body]
        # a frame is (set, method, index): dumps of the same set add candidates to its frames
        key = [f'{n}:{r[0]}:{r[col["frame"]]}' for n, r in zip(name, body)]
        mode = [r[col['mode']] for r in body]
        tape = hit
        sigma = [float(r[col['sigma_theta_deg']]) if 'sigma_theta_deg' in col else math.nan
                 for r in body]
    elif all(n in col for n in FEATURES + ('tape', 'hit', 'frame')):
        body = [r for r in body if not r[col['rejected']]] if 'rejected' in col else body
        x = [[float(r[col[n]]) for n in FEATURES] for r in body]
        tape = [float(r[col['tape']]) for r in body]
        hit = [float(r[col['hit']]) for r in body]
        false = [0.0] * len(body)
        name = ['bench_tape'] * len(body)
        key = [f'{path}:{r[col["frame"]]}' for r in body]
        mode = ['downward'] * len(body)
        sigma = [math.nan] * len(body)
    else:
        return None
    frame = [int(r[col['frame']]) for r in body]
    return dict(x=np.array(x, float).reshape(-1, len(FEATURES)), tape=np.array(tape, float),
                hit=np.array(hit, float), false=np.array(false, float), key=np.array(key),
                mode=np.array(mode), set=np.array(name), frame=np.array(frame),
                sigma=np.radians(np.array(sigma, float)))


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


def best_rows(key: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Return the index of each frame's best-scored row."""
    order = np.lexsort((-z, key))
    first = np.r_[True, key[order][1:] != key[order][:-1]]
    return order[first]


def fit_model(d: dict, rows: np.ndarray) -> tuple[np.ndarray, float]:
    """Return the composed logistic model (ranking fit, then Platt scaling) fitted on rows."""
    x = d['x'][rows]
    weights, bias = fit(x, d['tape'][rows])
    z = x @ weights + bias
    best = best_rows(d['key'][rows], z)
    (scale,), shift = fit(z[best, None], d['hit'][rows][best], penalty=0.0)
    return weights * scale, bias * scale + shift


def probability(x: np.ndarray, model: tuple[np.ndarray, float]) -> np.ndarray:
    """Return the model's probability of each row."""
    weights, bias = model
    return 1.0 / (1.0 + np.exp(-np.clip(x @ weights + bias, -50, 50)))


def mount_of(mode: np.ndarray) -> np.ndarray:
    """Return each row's reported features' camera (``MOUNTS``): a tilted frame's virtual one."""
    return np.where(mode == 'tilted', MOUNTS[1], MOUNTS[0])


def reported_terms(d: dict, rows: np.ndarray, model) -> np.ndarray:
    """Return the rows' terms of the reported line's calibration (``REPORTED_TERMS``)."""
    p = np.clip(probability(d['x'][rows], model), 1e-9, 1 - 1e-9)
    virtual = mount_of(d['mode'][rows]) == MOUNTS[1]
    tolerance = np.radians(np.where(virtual, TUNING.right_theta_virtual_deg,
                                    TUNING.right_theta_deg))
    ratio = np.array([sigma_ratio(s, t, TUNING)
                      for s, t in zip(np.nan_to_num(d['sigma'][rows]), tolerance)])
    logit = np.log(p / (1 - p))
    return np.column_stack((logit, ratio, np.ones(len(rows)), logit * ratio))


def reported_probability(d: dict, rows: np.ndarray, model, reported: dict | None) -> np.ndarray:
    """Return the rows' probability of being right: the model's, recalibrated per mount."""
    if reported is None:
        return probability(d['x'][rows], model)
    terms = reported_terms(d, rows, model)
    coef = np.array([reported[m] for m in mount_of(d['mode'][rows])])
    return 1.0 / (1.0 + np.exp(-np.clip((terms * coef).sum(axis=1), -50, 50)))


# the terms fitted per mount (the others held: score 1, sigma, bias and score_sigma 0): the
# score's scale and its change with the features' sigma, through the gate (z = 0 stays 0.5:
# every line keeps the finder's gate decision; a line whose features are uncertain is brought
# towards 0.5). With 'sigma' and 'bias' the dev seeds' false lines fall, but lines the tests
# hold right go (a tape ending in view, a clear tape's score of 0.9) and the gate moves.
TERMS = {'downward': ('score', 'score_sigma'), 'virtual': ('score', 'score_sigma')}


def order_kept(coef: np.ndarray) -> bool:
    """Return whether a mount's calibration keeps the finder's order at every sigma."""
    a, c = coef[REPORTED_TERMS.index('score')], coef[REPORTED_TERMS.index('score_sigma')]
    return all(a + c * r > 0.0 for r in TUNING.sigma_ratio_log_range)


def fit_reported(d: dict, rows: np.ndarray, model, terms: dict = TERMS) -> dict:
    """
    Return the reported line's calibration per mount, fitted on each frame's best line.

    Per mount, a logistic fit of a hit on that mount's ``terms`` of the model's logit, the
    features' ``sigma_ratio``, a bias and the logit times the ratio (the others held: score 1,
    the rest 0).
    """
    best = rows[best_rows(d['key'][rows], probability(d['x'][rows], model))]
    best = best[np.isfinite(d['sigma'][best]) & (d['set'][best] != 'bench_tape')]
    x_all = reported_terms(d, best, model)
    mounts = mount_of(d['mode'][best])
    out = {}
    for m in MOUNTS:
        sel = mounts == m
        coef = np.array([1.0 if n == 'score' else 0.0 for n in REPORTED_TERMS])
        cols = [i for i, n in enumerate(REPORTED_TERMS) if n != 'bias' and n in terms.get(m, ())]
        if sel.sum() >= 10 and cols:
            w, b = fit(x_all[sel][:, cols], d['hit'][best][sel], penalty=0.0,
                       bias='bias' in terms.get(m, ()))
            coef[cols], coef[REPORTED_TERMS.index('bias')] = w, b
        out[m] = coef
    return out


def noise_floor(p: np.ndarray, draws: int = 200) -> float:
    """Return the median ECE of a perfectly calibrated model's lines (outcomes drawn from p)."""
    rng = np.random.default_rng(0)
    return float(np.median([calibration_error(p, (rng.random(len(p)) < p).astype(float))
                            for _ in range(draws)])) if len(p) else float('nan')


def ece_table(d: dict, rows: np.ndarray, model, reported: dict | None = None
              ) -> tuple[list[str], dict]:
    """Return the per set and mode ECE lines (all best candidates, gated) and the values."""
    p = probability(d['x'][rows], model)
    best = rows[best_rows(d['key'][rows], p)]
    p = reported_probability(d, best, model, reported)
    hit, gated = d['hit'][best], p >= GATE
    lines = ['| set | mode | frames | ECE | lines >= 0.5 | ECE >= 0.5 | if calibrated | hit % | '
             'false % |', '|---|---|---|---|---|---|---|---|---|']
    values = {}
    groups = [(s, m) for s in np.unique(d['set'][best]) for m in np.unique(d['mode'][best])]
    for s, m in groups + [('all', 'all')]:
        sel = np.ones(len(best), bool) if s == 'all' else \
            (d['set'][best] == s) & (d['mode'][best] == m)
        if not sel.any():
            continue
        e_all = calibration_error(p[sel], hit[sel])
        e_gate = calibration_error(p[sel & gated], hit[sel & gated])
        values[f'{s} {m}'] = round(e_gate, 4)
        lines.append(f'| {s} | {m} | {sel.sum()} | {e_all:.3f} | {(sel & gated).sum()} | '
                     f'{e_gate:.3f} | {noise_floor(p[sel & gated]):.3f} | '
                     f'{100 * hit[sel & gated].sum() / sel.sum():.1f} | '
                     f'{100 * d["false"][best][sel & gated].sum() / sel.sum():.1f} |')
    return lines, values


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('csv', nargs='+')
    ap.add_argument('--out', default=str(Path(__file__).with_name('confidence.json')))
    ap.add_argument('--check-only', action='store_true',
                    help='report the model in --out on the CSVs; fit and write nothing')
    ap.add_argument('--drop', default='',
                    help='comma-separated features held at weight 0 (left out of the fit)')
    ap.add_argument('--reported-only', action='store_true',
                    help="keep --out's evidence weights; fit only the reported line's "
                    'calibration (after a change to the centreline features)')
    ap.add_argument('--terms', action='append', default=[], metavar='MOUNT=TERM+...',
                    help="the reported line's terms fitted for a mount (default: "
                    + ', '.join(f"{m}={'+'.join(t)}" for m, t in TERMS.items()) + ')')
    a = ap.parse_args()
    drop = [n for n in a.drop.split(',') if n]
    terms = dict(TERMS)
    for entry in a.terms:
        mount, _, names = entry.partition('=')
        terms[mount] = tuple(n for n in names.split('+') if n)
        if mount not in MOUNTS or not set(terms[mount]) <= set(REPORTED_TERMS):
            print(f'fit_confidence: --terms {entry}: a mount of {", ".join(MOUNTS)} and terms '
                  f'of {", ".join(REPORTED_TERMS)}', file=sys.stderr)
            return 2
    unknown = [n for n in drop if n not in FEATURES]
    if unknown:
        print(f'fit_confidence: --drop {", ".join(unknown)}: no such feature; the features are '
              f'{", ".join(FEATURES)}', file=sys.stderr)
        return 2
    parts = [read(path) for path in a.csv]
    if not all(parts) or not all(len(d['x']) for d in parts):
        need = FEATURES + ('tape', 'hit', 'frame')
        print(f'fit_confidence: {", ".join(a.csv)}: each needs the columns {need} (bench_tape) '
              'or method, frame, mode, hit, far, confidence and the features (a dump)',
              file=sys.stderr)
        return 2
    d = {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}
    # the same candidate reported by several dumps counts once
    _, first = np.unique(np.column_stack((d['key'], np.round(d['x'], 4).astype(str))), axis=0,
                         return_index=True)
    d = {k: v[np.sort(first)] for k, v in d.items()}
    x_all = d['x'].copy()
    if drop:                      # a column of zeros gets weight 0 under the ridge
        d['x'][:, [FEATURES.index(n) for n in drop]] = 0.0
    every = np.arange(len(d['x']))
    shipped = json.loads(Path(a.out).read_text()) if Path(a.out).exists() else {}
    if a.check_only or a.reported_only:
        d['x'] = x_all
        fixed = (np.array(shipped['weights'], float), float(shipped['bias']))
    if a.check_only:
        reported = load_reported(Path(a.out))
        print(f'{a.out} on all frames (the finder\'s score, then the reported line\'s):\n')
        print('\n'.join(ece_table(d, every, fixed)[0]))
        print()
        print('\n'.join(ece_table(d, every, fixed, reported)[0]))
        return 0
    even, odd = every[d['frame'] % 2 == 0], every[d['frame'] % 2 == 1]
    print('held out: fitted on the even frames, the expected calibration error on the odd '
          'ones (best candidate of each frame; and the lines the 0.5 gate reports)\n')
    model_even = fixed if a.reported_only else fit_model(d, even)
    print('\n'.join(ece_table(d, odd, model_even, fit_reported(d, even, model_even, terms))[0]))
    model = fixed if a.reported_only else fit_model(d, every)
    reported = fit_reported(d, every, model, terms)
    reversed_ = [m for m in MOUNTS if not order_kept(reported[m])]
    if reversed_:
        print(f'fit_confidence: the reported calibration of {", ".join(reversed_)} would '
              'reverse the finder\'s order at some sigma (score + score_sigma x sigma_ratio <= '
              f'0 within {TUNING.sigma_ratio_log_range}); nothing written', file=sys.stderr)
        return 2
    weights, bias = model
    print('\nthe finder\'s score on all frames:\n')
    print('\n'.join(ece_table(d, every, model)[0]))
    lines, per_set = ece_table(d, every, model, reported)
    print('\nthe model written, fitted on all frames, on all frames:\n')
    print('\n'.join(lines))
    print('\nthe reported line\'s calibration: ' + '; '.join(
        f'{m}: ' + ', '.join(f'{n} {v:.3f}' for n, v in zip(REPORTED_TERMS, reported[m]))
        for m in MOUNTS))
    p = reported_probability(d, every, model, reported)
    best = best_rows(d['key'], probability(d['x'], model))
    p, hit, false, mode = p[best], d['hit'][best], d['false'][best], d['mode'][best]
    for m in np.unique(mode):
        sel = mode == m
        print(f'\n{m}: {sel.sum()} frames, expected calibration error '
              f'{calibration_error(p[sel], hit[sel]):.3f}\n')
        print('\n'.join(reliability(p[sel], hit[sel])))
        print('\n| accept | hit % | false % |\n|---|---|---|')
        for accept in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9):
            ok = sel & (p >= accept)
            print(f'| {accept:.1f} | {100 * hit[ok].sum() / sel.sum():.1f} | '
                  f'{100 * false[ok].sum() / sel.sum():.1f} |')
    ece = calibration_error(p, hit)
    names = ', '.join(Path(path).name for path in a.csv)
    out = shipped if a.reported_only else {
        'features': list(FEATURES), 'weights': [round(float(w), 4) for w in weights],
        'bias': round(bias, 4), 'candidates': len(d['x']), 'frames': len(best), 'dropped': drop,
        'fitted_on': names}
    out.update({'ece': round(ece, 4), 'ece_at_gate': per_set,
                'reported': {m: dict(zip(REPORTED_TERMS, np.round(reported[m], 4).tolist()))
                             for m in MOUNTS},
                'reported_fitted_on': names,
                'reported_terms': {m: list(t) for m, t in terms.items()}})
    out.pop('ece_per_mode', None)
    Path(a.out).write_text(json.dumps(out, indent=2) + '\n')
    print(f'\n{len(d["x"])} candidates, {len(best)} frames, {int(hit.sum())} hits; '
          f'expected calibration error of the best {ece:.3f}; wrote {a.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
