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
}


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
