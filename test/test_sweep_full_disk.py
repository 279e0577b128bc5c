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

"""A sweep on a full disk: one line, nothing lost, and the same command resumes it."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _recording_faults import full_disk  # noqa: E402
from _sweep_helpers import write_spec  # noqa: E402

from visionpf_ros.sweep import cli  # noqa: E402

PAGE = 4096


def fill(folder: Path, leave: int) -> Path:
    """Fill the filesystem of ``folder`` up to ``leave`` free bytes; return the filler."""
    filler = folder / "filler"
    stats = os.statvfs(folder)
    free = stats.f_bavail * stats.f_frsize
    filler.write_bytes(b"\0" * max(free - leave, 0))
    return filler


@pytest.mark.slow
def test_a_full_disk_while_rows_are_written_is_one_line_and_resumes(tmp_path, capsys):
    spec = write_spec(tmp_path, runs=3)
    with full_disk(tmp_path, size=256 << 10) as disk:
        if not disk.mounted:
            pytest.skip("no tmpfs can be mounted here (needs root)")
        output = disk.root / "out"
        filler = fill(disk.root, leave=3 * PAGE)  # the lock, spec.yaml and no row
        rc = cli.main(["run", str(spec), "--output", str(output), "--workers", "1",
                       "--no-progress"])
        err = capsys.readouterr().err
        assert rc == 1, err
        assert "cannot write the results" in err and "Traceback" not in err, err
        assert "run the same command again" in err
        written = (output / "runs.jsonl").read_text(encoding="utf-8").splitlines()
        for line in written[:-1]:  # only a last line may be cut
            json.loads(line)
        filler.unlink()
        assert cli.main(["run", str(spec), "--output", str(output), "--workers", "1",
                         "--no-progress"]) == 0
    capsys.readouterr()
