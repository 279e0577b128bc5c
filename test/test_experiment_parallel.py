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
``experiment --jobs N``: the cases side by side, one process and private ROS domain each.

The children run as the user runs the experiment (no ROS_DOMAIN_ID given): each claims its
own domain, so the test session's domain is not used by them and they cannot hear it.
"""
from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _experiment_helpers import MCAP_MAGIC, stop_and_wait  # noqa: E402
from _packaging_helpers import REPO_ROOT, source_tree_env  # noqa: E402
from _polling import exited, poll  # noqa: E402
from visionpf_ros.experiment.run import case_workers  # noqa: E402


def experiment_env() -> dict[str, str]:
    env = source_tree_env()
    env.pop("ROS_DOMAIN_ID", None)   # as a user runs it: the experiment claims domains
    return env


def run_experiment(out: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "visionpf_ros.experiment", "--no-images",
                           "--no-progress", "--output", str(out), *args],
                          cwd=REPO_ROOT, env=experiment_env(), capture_output=True, text=True,
                          timeout=600)


def test_cases_share_one_system_when_they_must(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    assert case_workers(None, 3, live=False) == min(3, __import__("os").cpu_count() or 1)
    assert case_workers(8, 3, live=False) == 3
    assert case_workers(2, 3, live=True) == 1        # one live bridge, one system
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert case_workers(2, 3, live=False) == 1       # the user's domain: they would collide


@pytest.mark.slow
def test_case_processes_start_with_one_blas_thread_unless_the_user_says(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A case's process gets OPENBLAS_NUM_THREADS=1, the user's value wins, the parent's stays."""
    from visionpf_ros.experiment.parallel import CHILD_ENVIRONMENT, _environment

    def child_sees() -> str:
        return subprocess.run([sys.executable, "-c", "import os; print(os.environ.get("
                               "'OPENBLAS_NUM_THREADS', 'unset'))"], capture_output=True,
                              text=True, check=True).stdout.strip()

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    with _environment(CHILD_ENVIRONMENT):
        assert child_sees() == "1"
    assert child_sees() == "unset"
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    with _environment(CHILD_ENVIRONMENT):
        assert child_sees() == "2"
    assert child_sees() == "2"


def test_parallel_cases_give_the_sequential_bags_metrics(tmp_path: Path) -> None:
    cases = ["--cases", "exact", "adaptive", "--duration", "3"]
    one = run_experiment(tmp_path / "one", *cases, "--jobs", "1")
    two = run_experiment(tmp_path / "two", *cases, "--jobs", "2")
    assert one.returncode == 0, one.stderr[-3000:]
    assert two.returncode == 0, two.stderr[-3000:]
    assert "2 cases at a time, a private ROS domain each" in two.stderr
    assert (tmp_path / "two" / "metrics.csv").read_text() == \
        (tmp_path / "one" / "metrics.csv").read_text()
    for case in ("exact", "adaptive"):
        assert (tmp_path / "two" / "bags" / case / f"{case}_0.mcap").stat().st_size > 0


def test_a_case_started_ahead_is_built_early_and_runs_when_a_slot_frees(tmp_path: Path) -> None:
    """One worker, two cases: the second starts up while the first runs, then waits its turn."""
    from visionpf_ros.bringup import params as paramfile
    from visionpf_ros.bringup.system import default_params_file
    from visionpf_ros.experiment import parallel
    from visionpf_ros.experiment.run import CASES

    base = paramfile.load_parameter_file(default_params_file())
    jobs = [parallel.CaseJob(CASES[name], base, tmp_path, 2.0, 0, None, 120.0, "warn", False)
            for name in ("exact", "adaptive")]
    with pytest.MonkeyPatch.context() as env:
        env.delenv("ROS_DOMAIN_ID", raising=False)
        ended = parallel.run_cases(jobs, 1, lambda done: None, lambda: False)
    (first, _), (second, runs) = ended
    assert first.completed and second.completed and second.sim_time >= 2.0
    assert float(runs[0].pose.t[0]) < 0.1  # recorded from its start: the recorder's gate first
    assert second.phases["gated"] < first.phases["ran"]  # at its start gate during the first
    assert second.phases["ready"] >= first.phases["ran"]  # and run only once that was done


@pytest.mark.slow
def test_bad_parameters_of_a_parallel_case_are_one_line(tmp_path: Path) -> None:
    tree = yaml.safe_load((REPO_ROOT / "config" / "paper.yaml").read_text())
    tree["/**/sim_node"]["ros__parameters"]["path_waypoints"] = [-2.5, -1.0, 2.5, -1.0, 2.5]
    tree["/**/sim_node"]["ros__parameters"]["path_type"] = "waypoints"
    params = tmp_path / "bad.yaml"
    params.write_text(yaml.safe_dump(tree))
    result = run_experiment(tmp_path / "out", "--params-file", str(params), "--duration", "1",
                            "--cases", "exact", "adaptive", "--jobs", "2")
    assert result.returncode == 2, result.stderr[-3000:]
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("experiment: invalid parameters (") and "case exact: " in last
    assert "path_waypoints needs x, y pairs, got 5 numbers" in last


@pytest.mark.slow
def test_sigterm_to_the_parent_stops_every_case_with_finished_bags(tmp_path: Path) -> None:
    """Also the case started ahead, still waiting for its slot: its bag is finished too."""
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "visionpf_ros.experiment", "--duration", "60",
                             "--cases", "exact", "adaptive", "nonadaptive", "--jobs", "2",
                             "--no-images", "--no-progress", "--output", str(out)],
                            cwd=REPO_ROOT, env=experiment_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    bags = [out / "bags" / case / f"{case}_0.mcap" for case in ("exact", "adaptive")]
    held = out / "bags" / "nonadaptive" / "nonadaptive_0.mcap"
    try:
        poll(lambda: all(b.exists() and b.stat().st_size > 20000 for b in bags)
             and held.exists(), 120, period=0.2, abort=exited(proc))
    finally:   # SIGTERM to the parent alone: it must tell its children
        err = stop_and_wait(proc, signal.SIGTERM, 60)
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted" in err
    for bag in bags + [held]:
        assert bag.read_bytes()[-8:] == MCAP_MAGIC   # each recorder finished its file
