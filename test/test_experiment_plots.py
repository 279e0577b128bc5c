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
Metrics and figures from bags.

Synthetic bags written with the recording package's writer, numbers checked against an
independent reading (mcap + mcap_ros2) and closed forms.
"""
from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _experiment_helpers import (peak_torque_from_bag, read_topic_independently,  # noqa: E402
                                 write_synthetic_bag)

from visionpf_ros.experiment import plots  # noqa: E402
from visionpf_ros.experiment.bagdata import load_run  # noqa: E402
from visionpf_ros.core.run_metrics import (compute_metrics, integral_abs,  # noqa: E402
                                           settling_time)


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("bags")
    out = {"fast": root / "fast", "slow": root / "slow"}
    write_synthetic_bag(out["fast"], "fast", settle_rate=1.5, torque_amplitude=3.0,
                        metadata={"case_label": "fast decay"})
    write_synthetic_bag(out["slow"], "slow", settle_rate=0.3, torque_amplitude=7.0)
    return out


def test_settling_time_rules() -> None:
    t = np.arange(6) * 1.0
    assert settling_time(t, [np.array([1, 1, 0, 1, 0, 0.0])], 0.5) == 4.0
    assert settling_time(t, [np.zeros(6)], 0.5) == 0.0
    assert math.isnan(settling_time(t, [np.array([0, 0, 0, 0, 0, 1.0])], 0.5))
    assert math.isnan(settling_time(t, [np.array([0, 0, 0, 0, 0, np.nan])], 0.5))
    # both signals must be inside
    assert settling_time(t, [np.zeros(6), np.array([1, 1, 1, 0, 0, 0.0])], 0.5) == 3.0
    assert integral_abs(t, -np.ones(6)) == pytest.approx(5.0)


def test_run_series_come_from_the_bag(bags: dict[str, Path]) -> None:
    run = load_run(bags["fast"])
    assert run.name == "fast" and run.label == "fast: fast decay"
    raw = read_topic_independently(bags["fast"], "/wheel_torques")
    assert len(run.torques) == len(raw) == 401
    np.testing.assert_allclose(run.torques["tau_left"], [m.data[0] for _, m in raw])
    poses = read_topic_independently(bags["fast"], "/sim/ground_truth/pose")
    np.testing.assert_allclose(run.pose["x"], [m.pose.position.x for _, m in poses])
    assert run.pose.t[0] == 0.0 and run.duration == pytest.approx(4.0)


def test_metrics_match_independent_numbers(bags: dict[str, Path]) -> None:
    fast = compute_metrics(load_run(bags["fast"]))
    slow = compute_metrics(load_run(bags["slow"]))
    assert fast.peak_torque_nm == pytest.approx(peak_torque_from_bag(bags["fast"]))
    assert slow.peak_torque_nm == pytest.approx(peak_torque_from_bag(bags["slow"]))
    both = np.array([v for _, m in read_topic_independently(bags["slow"], "/wheel_torques")
                     for v in m.data])
    assert slow.rms_torque_nm == pytest.approx(float(np.sqrt(np.mean(both ** 2))))
    # |theta| = 0.8 exp(-1.5 t) < 0.05 from t = ln(16) / 1.5 = 1.848 s; features every 0.1 s
    assert fast.settling_time_s == pytest.approx(1.9)
    assert math.isnan(slow.settling_time_s)  # 0.8 exp(-1.2) = 0.24 at the end
    # IAE of 0.6 exp(-1.5 t) over [0, 4] s, trapezoid on 0.1 s samples
    assert fast.iae_rho_s == pytest.approx(0.4 * (1 - math.exp(-6.0)), rel=2e-3)
    last_state = read_topic_independently(bags["fast"], "/controller/state")[-1][1]
    final = dict(zip(last_state.name, last_state.position))
    for name in ("gamma", "q1", "q2", "q3", "q4"):
        assert getattr(fast, name) == pytest.approx(final[name])


@pytest.mark.slow
def test_plot_command_writes_figures_and_metrics(bags: dict[str, Path], tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plots"
    assert plots.main([str(bags["fast"]), str(bags["slow"] / "slow_0.mcap"), "-o", str(out)]) == 0
    for name in plots.FIGURES.values():
        png = out / name
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size > 10_000
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert [r["case"] for r in rows] == ["fast", "slow"]
    assert float(rows[0]["peak_torque_nm"]) == pytest.approx(peak_torque_from_bag(bags["fast"]))
    printed = capsys.readouterr().out
    assert "fig 4" in printed and "| fast |" in printed and "not settled" in printed


def test_figures_have_titles_labels_and_legends(bags: dict[str, Path], tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    seen = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: seen.append(fig) or path)
    runs = [load_run(bags["fast"]), load_run(bags["slow"])]
    plots.plot_all(runs, tmp_path)
    assert len(seen) == 4
    for fig in seen:
        axes = fig.get_axes()
        assert axes[0].get_title().startswith("Fig. ")
        for ax in axes:
            assert "[" in ax.get_ylabel()  # every axis says its unit
            assert ax.get_legend() is not None
            assert len(ax.get_lines()) >= 2
        assert "[" in axes[-1].get_xlabel()
    # fig 6 compares with the true values: one dashed line per estimate
    truth = [line.get_ydata()[0] for ax in seen[2].get_axes() for line in ax.get_lines()
             if line.get_linestyle() == "--"]
    assert truth == pytest.approx([1.0, 0.5, 0.5, 0.2, 2.5])


def test_figures_after_the_warm_up_are_the_same_files(bags: dict[str, Path],
                                                      tmp_path: Path) -> None:
    """The experiment warms matplotlib up on one run while its last case runs: no trace."""
    import matplotlib.pyplot as plt

    runs = [load_run(bags["fast"]), load_run(bags["slow"])]
    plots.plot_all(runs, tmp_path / "cold")
    open_before = plt.get_fignums()
    plots.warm_up(runs[1:])
    assert plt.get_fignums() == open_before  # every figure it drew is closed
    plots.plot_all(runs, tmp_path / "warm")
    for name in plots.FIGURES.values():
        assert (tmp_path / "warm" / name).read_bytes() == (tmp_path / "cold" / name).read_bytes()


def test_plot_command_rejects_missing_bag(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match="^2$"):  # argparse's usage error
        plots.main([str(tmp_path / "nope")])
    assert f"no such bag: {tmp_path / 'nope'}" in capsys.readouterr().err


def test_torques_logged_on_a_wall_clock_are_realigned(tmp_path: Path) -> None:
    bag = tmp_path / "wall"
    write_synthetic_bag(bag, "wall", duration=1.0, torque_log_offset_ns=1_797_000_000 * 10**9)
    run = load_run(bag)
    assert run.torques.t[0] == pytest.approx(0.0) and run.torques.t[-1] == pytest.approx(1.0)


def test_plot_command_takes_a_results_folder(bags: dict[str, Path], tmp_path: Path) -> None:
    import shutil

    results = tmp_path / "results"
    for name, bag in bags.items():
        shutil.copytree(bag, results / "bags" / name)
    assert plots.expand_bags([results]) == [results / "bags" / "fast", results / "bags" / "slow"]
    assert plots.main([str(results), "-o", str(tmp_path / "out"), "--figures", "4"]) == 0
    assert [p.name for p in (tmp_path / "out").glob("*.png")] == ["fig4_paths.png"]
    assert "| slow |" in (tmp_path / "out" / "metrics.md").read_text()
