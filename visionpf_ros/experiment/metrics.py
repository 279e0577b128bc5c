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
The per-run metrics table of the experiment (docs/experiment.md), as Markdown and CSV.

The metrics themselves (:class:`RunMetrics`, :func:`compute_metrics`) are
``visionpf_ros.core.run_metrics``, shared with the sweep and the simulator's closed loop.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import asdict, fields
from typing import Iterable

from visionpf_ros.core.run_metrics import SETTLING_TOLERANCE, RunMetrics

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
    "robot": "robot",
    "cross_track_rms_cm": "cross-track RMS [cm]",
    "cross_track_max_cm": "cross-track max [cm]",
    "line_lost_events": "line-lost events",
    "false_line_events": "false-line events",
    "end_overshoot_m": "end overshoot [m]",
    "saturated_ticks_pct": "saturated ticks [%]",
}
# columns appended after the paper's (their NaN is an empty CSV cell, not "nan")
APPENDED = ("robot", "cross_track_rms_cm", "cross_track_max_cm", "line_lost_events",
            "false_line_events", "end_overshoot_m", "saturated_ticks_pct")
COUNTS = ("line_lost_events", "false_line_events")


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
            elif n in COUNTS and isinstance(v, float) and math.isfinite(v):
                cells.append(str(int(v)))
            else:
                cells.append(_format(v))
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"Settling: |rho| and |theta| below {SETTLING_TOLERANCE:g} (on a curved path "
              "|theta| below pi/2: docs/sweep.md, \"Verdicts on curves\") from then to the end "
              "(ground truth). IAE: integral of |rho| dt. Torques: both wheels' samples of "
              "/wheel_torques. gamma, q1..q4: last estimates on /controller/state. Cross-track, "
              "line-lost and false-line events, end overshoot: ground truth over the track "
              "window (docs/experiment.md, \"Track metrics\"). Saturated ticks: controller "
              "ticks with a wheel torque at its limit."]
    return "\n".join(lines) + "\n"


def csv_table(rows: Iterable[RunMetrics]) -> str:
    out = io.StringIO()
    names = [f.name for f in fields(RunMetrics)]
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(names)
    for row in rows:
        values = asdict(row)
        writer.writerow([_csv_cell(n, values[n]) for n in names])
    return out.getvalue()


def _csv_cell(name: str, value: object) -> object:
    if name in COUNTS and isinstance(value, float) and math.isfinite(value):
        return int(value)
    if name in APPENDED and isinstance(value, float) and not math.isfinite(value):
        return ""
    return repr(value) if isinstance(value, float) else value
