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

"""The summary's statistics on hand-made rows: convergence counts, the paired statistic."""
from __future__ import annotations

import math
from pathlib import Path

from visionpf_ros.sweep.spec import parse_spec
from visionpf_ros.sweep.summary import paired, wilson, worst_runs, write_summary


def row(seed: int, law: str, settle: float, verdict: str | None = None, **extra) -> dict:
    verdict = verdict or ("converged" if math.isfinite(settle) else "not_converged")
    return {"run_id": f"s{seed}_{law}", "seed": seed, "law": law, "verdict": verdict,
            "settling_time_s": settle, "iae_rho_s": 1.0, "peak_torque_nm": 2.0,
            "final_rho": 0.5, "line_frames": 10, "error": "", "reversed_settling_s": math.nan,
            "mass_ratio": 1.0 + seed, **extra}


ROWS = [
    row(0, "adaptive", 5.0), row(0, "nonadaptive", 10.0),        # faster, ratio 0.5
    row(1, "adaptive", 8.0), row(1, "nonadaptive", 4.0),         # slower, ratio 2
    row(2, "adaptive", 6.0), row(2, "nonadaptive", math.nan),    # only adaptive settles
    row(3, "adaptive", math.nan, "failed"), row(3, "nonadaptive", 3.0),  # not compared
    row(4, "adaptive", 7.0), row(4, "nonadaptive", 7.0 * 4),     # faster, ratio 0.25
]


def test_paired_statistic() -> None:
    p = paired(ROWS, "adaptive", "nonadaptive")
    assert (p["seeds"], p["faster"], p["slower"], p["ties"]) == (4, 3, 1, 0)
    assert (p["both_settled"], p["only_a"], p["only_b"]) == (3, 1, 0)
    assert p["median_ratio"] == 0.5


def test_worst_runs_put_failures_first() -> None:
    assert [r["seed"] for r in worst_runs(ROWS, "adaptive", 3)] == [3, 1, 4]
    assert [r["seed"] for r in worst_runs(ROWS, "nonadaptive", 2)] == [2, 4]


def test_wilson_interval() -> None:
    lo, hi = wilson(50, 100)
    assert 0.40 < lo < 0.41 and 0.59 < hi < 0.60
    assert wilson(0, 10)[0] == 0.0


def test_summary_text(tmp_path: Path) -> None:
    spec = parse_spec({"runs": 5, "laws": ["nonadaptive", "adaptive"],
                       "factors": {"mass_ratio": {"uniform": [1.0, 5.0]}}}, "x/my.yaml")
    text = write_summary(ROWS, spec, tmp_path, {})
    assert "| adaptive | 5 | 4 | 80.0 % (37.6-96.4) | 0 | 0 (0) | 1 |" in text
    assert "**adaptive settles faster than nonadaptive in 75.0 % of seeds** (3 of 4" in text
    assert "median ratio t_adaptive / t_nonadaptive is **0.5**" in text
    # the command replays from the results folder, which holds the sweep as run
    assert f"./run.sh sweep replay {tmp_path} --seed 3 --law adaptive --output " \
        f"{tmp_path / 'replay' / 's3_adaptive'}`" in text
    assert (tmp_path / "summary.md").read_text(encoding="utf-8") == text


def test_figures_take_a_run_settled_from_its_first_sample(tmp_path: Path) -> None:
    from visionpf_ros.sweep.figures import draw_all

    spec = parse_spec({"runs": 5, "laws": ["nonadaptive", "adaptive"],
                       "factors": {"mass_ratio": {"uniform": [1.0, 5.0]}}}, "x/my.yaml")
    rows = ROWS + [row(5, "adaptive", 0.0), row(5, "nonadaptive", 2.0)]  # on the tape at t = 0
    figures = draw_all(rows, spec, tmp_path)
    assert figures and all(path.is_file() for path in figures.values())
