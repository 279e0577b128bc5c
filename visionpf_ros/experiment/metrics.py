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
Per-run metrics computed from a bag's time series (see docs/experiment.md).

- settling time [s]: the first time after which |rho| and |theta| (ground truth) stay below
  ``tolerance`` (0.05) for the rest of the run; NaN if they are not below it at the end.
- IAE of rho [s]: integral of |rho| over the run (trapezoid on the ground-truth samples).
- peak / RMS wheel torque [N m]: over both wheels' samples of ``/wheel_torques``.
- final estimates: the last gamma, q1..q4 of ``/controller/state``.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import asdict, dataclass, fields
from typing import Iterable, Sequence

import numpy as np

from visionpf_ros.core.control.controller import ESTIMATE_NAMES

from visionpf_ros.experiment.bagdata import RunData

SETTLING_TOLERANCE = 0.05


@dataclass(frozen=True)
class RunMetrics:
    case: str
    duration_s: float
    settling_time_s: float
    iae_rho_s: float
    final_rho: float
    final_theta_rad: float
    peak_torque_nm: float
    rms_torque_nm: float
    gamma: float
    q1: float
    q2: float
    q3: float
    q4: float


# column header (with units) for each field
HEADERS = {
    "case": "case",
    "duration_s": "sim time [s]",
    "settling_time_s": "settling time [s]",
    "iae_rho_s": "IAE rho [s]",
    "final_rho": "final rho",
    "final_theta_rad": "final theta [rad]",
    "peak_torque_nm": "peak torque [N m]",
    "rms_torque_nm": "RMS torque [N m]",
    "gamma": "gamma [1/m]",
    "q1": "q1",
    "q2": "q2",
    "q3": "q3",
    "q4": "q4",
}


def settling_time(t: np.ndarray, signals: Sequence[np.ndarray],
                  tolerance: float = SETTLING_TOLERANCE) -> float:
    """First sample time from which every signal stays strictly inside ``tolerance``."""
    if t.size == 0:
        return math.nan
    inside = np.ones(t.size, dtype=bool)
    for s in signals:
        inside &= np.abs(s) < tolerance  # NaN counts as outside
    if not inside[-1]:
        return math.nan
    outside = np.flatnonzero(~inside)
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def integral_abs(t: np.ndarray, x: np.ndarray) -> float:
    """Trapezoidal integral of |x| dt (NaN samples skipped)."""
    ok = np.isfinite(x)
    if ok.sum() < 2:
        return math.nan
    y = np.abs(x[ok])
    tt = t[ok]
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(tt)))


def compute_metrics(run: RunData, tolerance: float = SETTLING_TOLERANCE) -> RunMetrics:
    feats = run.true_features
    if len(feats):
        rho, theta = feats["rho"], feats["theta"]
        settle = settling_time(feats.t, (rho, theta), tolerance)
        iae = integral_abs(feats.t, rho)
        final_rho, final_theta = float(rho[-1]), float(theta[-1])
    else:
        settle = iae = final_rho = final_theta = math.nan
    if len(run.torques):
        both = np.concatenate([run.torques["tau_left"], run.torques["tau_right"]])
        peak = float(np.max(np.abs(both)))
        rms = float(np.sqrt(np.mean(both ** 2)))
    else:
        peak = rms = math.nan
    final = {}
    for name in ESTIMATE_NAMES:
        column = run.state.values.get(name)
        finite = column[np.isfinite(column)] if column is not None else np.zeros(0)
        final[name] = float(finite[-1]) if finite.size else math.nan
    return RunMetrics(run.name, run.duration, settle, iae, final_rho, final_theta, peak, rms,
                      **final)


def _format(value: object) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return "n/a"
        return f"{value:.4g}"
    return str(value)


def markdown_table(rows: Iterable[RunMetrics]) -> str:
    rows = list(rows)
    names = [f.name for f in fields(RunMetrics)]
    lines = ["| " + " | ".join(HEADERS[n] for n in names) + " |",
             "|" + "|".join("---" if n == "case" else "---:" for n in names) + "|"]
    for row in rows:
        values = asdict(row)
        cells = []
        for n in names:
            v = values[n]
            if n == "settling_time_s" and isinstance(v, float) and math.isnan(v):
                cells.append("not settled")
            else:
                cells.append(_format(v))
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"Settling: |rho| and |theta| below {SETTLING_TOLERANCE:g} from then to the end "
              "(ground truth). IAE: integral of |rho| dt. Torques: both wheels' samples of "
              "/wheel_torques. gamma, q1..q4: last estimates on /controller/state."]
    return "\n".join(lines) + "\n"


def csv_table(rows: Iterable[RunMetrics]) -> str:
    out = io.StringIO()
    names = [f.name for f in fields(RunMetrics)]
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(names)
    for row in rows:
        values = asdict(row)
        writer.writerow([repr(values[n]) if isinstance(values[n], float) else values[n]
                         for n in names])
    return out.getvalue()
