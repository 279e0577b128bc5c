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
Sweeps on curved tape: what the features saw, the replay commands of the summary, track metrics.

A one-run sweep on config/track.yaml's oval, reported from its results folder: the command the
summary writes replays the run with the ROS nodes, from any working folder, and the replay
makes the track metrics.
"""
from __future__ import annotations

import csv
import re
import shlex
from pathlib import Path

import pytest

from _sweep_helpers import write_spec
from visionpf_ros.sweep import cli
from visionpf_ros.sweep.results import ResultStore
from visionpf_ros.sweep.spec import load_spec
from visionpf_ros.sweep.worker import execute

pytestmark = pytest.mark.slow  # a core run and a ROS replay

REPO = Path(__file__).resolve().parents[1]


def test_the_summarys_replay_command_runs_and_makes_track_metrics(tmp_path, monkeypatch):
    path = write_spec(tmp_path, name="curve", runs=1, laws=["adaptive"], duration=8.0,
                      params_file=str(REPO / "config" / "track.yaml"), factors={})
    spec = load_spec(path)
    params_file, jobs = cli.build_jobs(spec)
    output = tmp_path / "results"
    store = ResultStore(output).open(spec, params_file)
    (row,) = execute(jobs[0])
    store.add([row])
    store.close()
    # curve features drive the controller: their frames are the ones that saw the tape
    assert row["frames"] == 80 and row["line_frames"] == row["frames"]
    assert row["heading_band_rad"] > 1.0  # the curve criterion
    path.unlink()  # the sweep file is gone: the folder's spec.yaml is enough
    assert cli.main(["report", str(output)]) == 0
    summary = (output / "summary.md").read_text(encoding="utf-8")
    (command,) = re.findall(r"`(\./run\.sh sweep replay [^`]*)`", summary)
    argv = shlex.split(command)
    assert argv[:3] == ["./run.sh", "sweep", "replay"]
    monkeypatch.chdir(tmp_path)  # not the repository
    assert cli.main(argv[2:] + ["--no-images", "--no-progress"]) == 0
    replay = Path(argv[argv.index("--output") + 1])
    assert (replay / "track_metrics.csv").is_file() and (replay / "fig4_paths.png").is_file()
    with (replay / "metrics.csv").open(encoding="utf-8") as handle:
        (metrics,) = list(csv.DictReader(handle))
    assert float(metrics["cross_track_max_cm"]) > 0.0
    assert metrics["end_overshoot_m"] == ""  # the oval is closed
    assert float(metrics["iae_rho_s"]) == pytest.approx(row["iae_rho_s"], rel=1e-9)
