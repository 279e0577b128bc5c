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

"""One run per output folder: a second experiment or sweep into a folder in use is refused."""
from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from visionpf_ros.experiment import run as experiment
from visionpf_ros.experiment.output_folder import OutputFolderInUse, claim_output_folder
from visionpf_ros.sweep import cli as sweep

REPO = Path(__file__).resolve().parent.parent


def test_a_second_claim_is_refused_naming_the_holder(tmp_path: Path) -> None:
    first = claim_output_folder(tmp_path / "out", "experiment")
    with pytest.raises(OutputFolderInUse, match=r"in use by experiment \(pid \d+\)"):
        claim_output_folder(tmp_path / "out", "sweep")
    first.close()
    claim_output_folder(tmp_path / "out", "sweep").close()  # free again once released


def test_a_killed_holder_leaves_the_folder_free(tmp_path: Path) -> None:
    code = ("import sys, time; from pathlib import Path\n"
            "from visionpf_ros.experiment.output_folder import claim_output_folder\n"
            "lock = claim_output_folder(Path(sys.argv[1]), 'holder'); print('held', flush=True)\n"
            "sys.stdin.read()\n")
    holder = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], cwd=REPO,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(OutputFolderInUse, match="holder"):
            claim_output_folder(tmp_path, "second")
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    claim_output_folder(tmp_path, "second").close()


def test_an_experiment_into_a_folder_in_use_is_refused_in_one_line(tmp_path: Path,
                                                                   capsys) -> None:
    held = claim_output_folder(tmp_path, "experiment")
    with pytest.raises(SystemExit) as stop:
        experiment.main(["--output", str(tmp_path), "--duration", "1", "--no-progress"])
    held.close()
    assert stop.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert "in use by experiment" in error and "Traceback" not in error
    assert not (tmp_path / "bags").exists()


def test_a_sweep_into_a_folder_in_use_is_refused_and_runs_nothing(tmp_path: Path,
                                                                  capsys) -> None:
    held = claim_output_folder(tmp_path, "sweep demo")
    rc = sweep.main(["run", str(REPO / "config" / "sweep.yaml"), "--output", str(tmp_path),
                     "--runs", "1", "--workers", "1", "--no-progress"])
    held.close()
    assert rc == 2
    err = capsys.readouterr().err
    assert "in use by sweep demo" in err and "Traceback" not in err
    assert not (tmp_path / "runs.csv").exists()
