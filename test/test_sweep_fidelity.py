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
The two fidelities of a sweep run agree, and concurrent ``ros`` runs are isolated.

``core`` (physics, camera, detector, predictor and law called directly) agrees with ``ros``
(the nodes in lockstep) seed by seed.
"""
from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import pytest

from _sweep_helpers import write_spec
from visionpf_ros.sweep import cli
from visionpf_ros.sweep.spec import load_spec
from visionpf_ros.sweep.worker import execute

pytestmark = pytest.mark.slow  # core and ROS runs of sweeps in Dask workers

AGREEMENT_FACTORS = {"mass_ratio": {"loguniform": [0.3, 3.0]},
                     "gamma_ratio": {"loguniform": [0.3, 3.0]},
                     "start_distance": {"uniform": [0.2, 1.5]},
                     "start_heading": {"uniform": [-1.5, 1.5]}}


def within(a: float, b: float, rel: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= rel * max(abs(a), abs(b))


def test_core_and_ros_agree_seed_by_seed(tmp_path: Path) -> None:
    # seeds 2-4 of this sweep: both laws settle, neither does, only the adaptive one does
    path = write_spec(tmp_path, name="agree", seed=2, runs=3, duration=10.0,
                      factors=AGREEMENT_FACTORS)
    _, jobs = cli.build_jobs(load_spec(path))
    verdicts = set()
    for job in jobs:
        core = execute(dataclasses.replace(job, fidelity="core"))
        ros = execute(dataclasses.replace(job, fidelity="ros"))
        for c, r in zip(core, ros):
            assert (c["run_id"], c["fidelity"], r["fidelity"]) == (r["run_id"], "core", "ros")
            assert c["error"] == r["error"] == ""
            assert c["verdict"] == r["verdict"], c["run_id"]
            assert within(c["settling_time_s"], r["settling_time_s"], 0.02), c["run_id"]
            for column in ("iae_rho_s", "rms_torque_nm", "final_gamma", "final_q4"):
                assert within(c[column], r[column], 0.02), (c["run_id"], column)
            assert c["frames"] == r["frames"] == 100
            verdicts.add((c["law"], c["verdict"]))
    assert {v for _, v in verdicts} == {"converged", "not_converged"}
    assert ("nonadaptive", "not_converged") in verdicts and ("adaptive", "converged") in verdicts


CONFIG = Path(__file__).resolve().parent.parent / "config"


@pytest.mark.parametrize("params_file, factors", [
    # a forward-tilted camera, never perfectly aligned (ground projection, virtual camera)
    ("tilted.yaml", {"camera_pitch": {"uniform": [0.6, 0.9]},
                     "camera_pitch_error": {"uniform": [-0.03, 0.03]},
                     "mass_ratio": {"loguniform": [0.3, 3.0]},
                     "start_distance": {"uniform": [0.05, 0.3]}}),
    # the oval (curvature measured by the detector, fed forward by the law)
    ("track.yaml", {"gamma_ratio": {"loguniform": [0.5, 2.0]},
                    "start_distance": {"uniform": [0.0, 0.4]},
                    "start_heading": {"uniform": [-0.3, 0.3]}}),
])
def test_core_and_ros_agree_on_tilted_mounts_and_curved_tracks(
        tmp_path: Path, params_file: str, factors: dict) -> None:
    path = write_spec(tmp_path, name="agree_ext", runs=1, laws=["adaptive"], duration=4.0,
                      params_file=str(CONFIG / params_file), factors=factors)
    (job,) = cli.build_jobs(load_spec(path))[1]
    (core,) = execute(dataclasses.replace(job, fidelity="core"))
    (ros,) = execute(dataclasses.replace(job, fidelity="ros"))
    assert core["error"] == ros["error"] == ""
    assert core["frames"] == ros["frames"] == 40 and core["line_frames"] == ros["line_frames"] > 0
    assert core["verdict"] == ros["verdict"]
    for column in ("iae_rho_s", "peak_torque_nm", "rms_torque_nm", "final_gamma", "final_q1"):
        assert core[column] == pytest.approx(ros[column], rel=1e-9), column


def read_rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "runs.csv").open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def test_two_ros_runs_at_once_are_isolated(tmp_path: Path) -> None:
    path = write_spec(tmp_path, name="pair", runs=2, laws=["adaptive"], duration=4.0,
                      fidelity="ros")
    output = tmp_path / "out"
    assert cli.main(["run", str(path), "--output", str(output), "--workers", "2",
                     "--no-progress"]) == 0
    a, b = read_rows(output)
    # they ran at the same time, in two processes, in two DDS domains
    assert float(a["started_at"]) < float(b["finished_at"])
    assert float(b["started_at"]) < float(a["finished_at"])
    assert a["worker"] != b["worker"] and a["ros_domain_id"] != b["ros_domain_id"]
    # each saw only its own system: one frame per image period and exactly the result
    # of the same seed alone without DDS (cross-talk would add frames and change it)
    _, jobs = cli.build_jobs(load_spec(path))
    for row, job in zip((a, b), jobs):
        (alone,) = execute(dataclasses.replace(job, fidelity="core"))
        assert row["error"] == "" and int(row["frames"]) == 40
        assert row["verdict"] == alone["verdict"]
        for column in ("iae_rho_s", "peak_torque_nm", "rms_torque_nm", "final_q1"):
            assert float(row[column]) == pytest.approx(alone[column], rel=1e-9), column


def test_replay_records_the_bag_of_a_sweep_run(tmp_path: Path) -> None:
    path = write_spec(tmp_path, name="replay", runs=1, laws=["adaptive"], duration=3.0)
    _, jobs = cli.build_jobs(load_spec(path))
    (row,) = execute(jobs[0])
    output = tmp_path / "replay"
    assert cli.main(["replay", str(path), "--seed", "0", "--law", "adaptive", "--output",
                     str(output), "--no-images", "--no-progress"]) == 0
    bag = output / "bags" / row["run_id"]
    assert any(bag.glob("*.mcap")) and (output / "fig4_paths.png").is_file()
    with (output / "metrics.csv").open(encoding="utf-8") as handle:
        (metrics,) = list(csv.DictReader(handle))
    # the bag of the ROS replay holds the sweep's run
    for column in ("iae_rho_s", "rms_torque_nm", "q1"):
        sweep_column = {"q1": "final_q1"}.get(column, column)
        assert float(metrics[column]) == pytest.approx(row[sweep_column], rel=1e-9), column
