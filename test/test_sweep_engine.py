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
The sweep on Dask distributed.

Outputs, resume, recorded failures, Ctrl-C, an unreachable scheduler, and an external
cluster reached by address giving the default's table.
"""
from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _polling import exited, wait_until
from _sweep_helpers import FailingClosedLoop, write_spec
from visionpf_ros.sweep import cli
from visionpf_ros.sweep.results import VOLATILE_COLUMNS

REPO_ROOT = Path(__file__).resolve().parent.parent


def rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "runs.csv").open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def stable(table: list[dict[str, str]]) -> list[dict[str, str]]:
    """Return the table without what differs between two runs of one sweep (timing, placement)."""
    return [{k: v for k, v in row.items() if k not in VOLATILE_COLUMNS} for row in table]


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("sweep")
    path = write_spec(folder)
    output = folder / "out"
    assert cli.main(["run", str(path), "--output", str(output), "--workers", "1",
                     "--no-progress"]) == 0
    return path, output


@pytest.mark.slow
def test_outputs(default_run: tuple[Path, Path]) -> None:
    _, output = default_run
    for name in ("runs.csv", "runs.parquet", "runs.jsonl", "summary.md", "spec.yaml",
                 "figures/settling_vs_factors.png", "figures/convergence_region.png",
                 "figures/histograms.png"):
        assert (output / name).is_file(), name
    table = rows(output)
    assert [(r["seed"], r["law"]) for r in table] == \
        [("0", "adaptive"), ("0", "nonadaptive"), ("1", "adaptive"), ("1", "nonadaptive")]
    for column in ("mass_ratio", "start_distance", "start_heading", "verdict", "settling_time_s",
                   "iae_rho_s", "peak_torque_nm", "rms_torque_nm", "final_gamma", "final_q4",
                   "wall_time_s", "error"):
        assert column in table[0], column
    assert all(r["verdict"] in ("converged", "not_converged") for r in table)
    # paired: both laws of a seed share its factors
    assert table[0]["mass_ratio"] == table[1]["mass_ratio"]
    import pyarrow.parquet as pq

    parquet = pq.read_table(output / "runs.parquet").to_pylist()
    assert [r["run_id"] for r in parquet] == [r["run_id"] for r in table]
    assert [repr(r["iae_rho_s"]) for r in parquet] == [r["iae_rho_s"] for r in table]
    summary = (output / "summary.md").read_text(encoding="utf-8")
    assert "## Convergence per law" in summary
    assert "adaptive settles faster than nonadaptive in" in summary
    assert "./run.sh sweep replay" in summary and "--seed 0 --law adaptive" in summary


@pytest.mark.slow
def test_resume_skips_finished_runs(default_run: tuple[Path, Path], tmp_path: Path,
                                    capsys) -> None:
    path, output = default_run
    before = (output / "runs.jsonl").read_text(encoding="utf-8")
    assert cli.main(["run", str(path), "--output", str(output), "--no-progress"]) == 0
    assert "4 already done" in capsys.readouterr().err
    assert (output / "runs.jsonl").read_text(encoding="utf-8") == before  # nothing re-run
    # more seeds: only the new ones run
    assert cli.main(["run", str(path), "--output", str(output), "--runs", "3", "--workers", "1",
                     "--no-progress"]) == 0
    lines = (output / "runs.jsonl").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 6 and "\n".join(lines[:4]) + "\n" == before
    assert {json.loads(line)["seed"] for line in lines[4:]} == {2}
    # another sweep in the same folder is refused
    other = write_spec(tmp_path, duration=3.0)
    assert cli.main(["run", str(other), "--output", str(output), "--no-progress"]) == 2
    assert "holds a different sweep (duration differ)" in capsys.readouterr().err


@pytest.mark.slow
def test_failing_runs_are_recorded_and_the_sweep_goes_on(tmp_path: Path) -> None:
    path = write_spec(tmp_path, runs=3)
    output = tmp_path / "out"
    assert cli.main(["run", str(path), "--output", str(output), "--workers", "1",
                     "--no-progress"], closed_loop=FailingClosedLoop()) == 0
    by_seed = {}
    for r in rows(output):
        by_seed.setdefault(r["seed"], []).append(r)
    assert all(r["verdict"] == "failed"
               and "RuntimeError: injected failure for seed 0" in r["error"] for r in by_seed["0"])
    assert all(r["verdict"] == "failed" and "NaN in peak_torque_nm" in r["error"]
               for r in by_seed["1"])
    assert all(r["verdict"] != "failed" and r["error"] == "" for r in by_seed["2"])
    assert "| 3 | " in (output / "summary.md").read_text(encoding="utf-8")


@pytest.mark.slow
def test_a_run_past_its_wall_timeout_is_recorded(tmp_path: Path) -> None:
    path = write_spec(tmp_path, runs=1, laws=["adaptive"], run_timeout=0.01)
    output = tmp_path / "out"
    assert cli.main(["run", str(path), "--output", str(output), "--workers", "1",
                     "--no-progress"]) == 0
    (row,) = rows(output)
    assert row["verdict"] == "failed"
    assert row["error"].startswith("TimeoutError: run exceeded the wall timeout of 0.01 s")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_fails_within_seconds(tmp_path: Path, capsys) -> None:
    path = write_spec(tmp_path)
    address = f"tcp://127.0.0.1:{free_port()}"
    started = time.monotonic()
    code = cli.main(["run", str(path), "--output", str(tmp_path / "o"), "--scheduler", address,
                     "--connect-timeout", "2"])
    elapsed = time.monotonic() - started
    assert code == 2 and elapsed < 10.0
    assert f"cannot reach the Dask scheduler at {address}" in capsys.readouterr().err
    missing = tmp_path / "nowhere.json"
    assert cli.main(["run", str(path), "--output", str(tmp_path / "o"), "--scheduler-file",
                     str(missing)]) == 2
    assert f"scheduler file not found: {missing}" in capsys.readouterr().err


@pytest.mark.slow
def test_a_cluster_reached_by_address_gives_the_default_table(
        default_run: tuple[Path, Path], tmp_path: Path) -> None:
    from distributed import LocalCluster

    path, output = default_run
    reference = [r for r in stable(rows(output)) if r["seed"] in ("0", "1")]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        remote = tmp_path / "remote"
        assert cli.main(["run", str(path), "--output", str(remote), "--scheduler",
                         cluster.scheduler_address, "--no-progress"]) == 0
    table = stable(rows(remote))
    assert table == reference
    assert {r["worker"] for r in rows(remote)} != {r["worker"] for r in rows(output)}


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_and_the_same_command_resumes(tmp_path: Path) -> None:
    path = write_spec(tmp_path, runs=40, laws=["adaptive"], duration=3.0)
    output = tmp_path / "out"
    command = [sys.executable, "-m", "visionpf_ros.sweep.cli", "run", str(path), "--output",
               str(output), "--workers", "1", "--no-progress"]
    path_var = f"{REPO_ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    env = {**os.environ, "PYTHONPATH": path_var}
    proc = subprocess.Popen(command, cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        jsonl = output / "runs.jsonl"
        wait_until(lambda: jsonl.is_file() and len(jsonl.read_text().splitlines()) >= 2, 120,
                   period=0.05, what="two finished runs", abort=exited(proc))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted after" in err and "Run the same command again to resume" in err
    assert "Traceback" not in err
    done = rows(output)
    assert 2 <= len(done) < 40
    assert len(done) == len((output / "runs.jsonl").read_text().splitlines())
    assert (output / "summary.md").is_file()
    # the same command again skips what is done
    proc = subprocess.run(command + ["--runs", str(len(done) + 1)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert f"{len(done)} already done" in proc.stderr
    assert len(rows(output)) == len(done) + 1
