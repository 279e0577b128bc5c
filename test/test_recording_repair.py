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
recover_bag never destroys its input.

It is killed (SIGKILL) at every step and at random moments, run again, and the original file is
always intact until the verified copy replaces it.

Issue 14, item 1: the old repair moved ``<name>_0.mcap`` to ``.truncated`` and rewrote it in
place, so an interrupted repair followed by a second one moved the partial copy over the
original (3633 readable messages -> 866).
"""
from __future__ import annotations

import hashlib
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _recorder_helpers import REPO_ROOT, subprocess_env  # noqa: E402

from visionpf_ros.recording import (BagWriter, load_metadata_file, read_bag,  # noqa: E402
                                    recover_bag, scan_bag)

TOPIC = "/repair/counter"
N_MESSAGES = 30_000

# The repair in a child process; on_stage kills it (SIGKILL, no clean-up of any kind) at the
# kill_at-th step; it prints every step it reaches.
CHILD = """
import os, signal, sys
from visionpf_ros.recording import recover_bag
kill_at, calls = int(sys.argv[2]), [0]
def on_stage(name):
    calls[0] += 1
    print(name, flush=True)
    if calls[0] == kill_at:
        os.kill(os.getpid(), signal.SIGKILL)
recover_bag(sys.argv[1], on_stage=on_stage)
print("done", flush=True)
"""


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def killed_bag(tmp_path_factory) -> Path:
    """Write a bag whose writer died mid-chunk: no summary, no footer, a torn last chunk."""
    bag = tmp_path_factory.mktemp("repair") / "killed"
    with BagWriter(bag, chunk_size=8192, compression="lz4") as writer:
        writer.add_topic(TOPIC, "std_msgs/msg/Float64MultiArray")
        for i in range(N_MESSAGES):
            writer.write(TOPIC, serialize_message(Float64MultiArray(data=[float(i)] * 8)),
                         1_000 + i)
    mcap = bag / "killed_0.mcap"
    os.truncate(mcap, int(mcap.stat().st_size * 0.8) + 3)
    return bag


class Original:
    """The killed bag copied into a fresh folder, with what its file holds."""

    def __init__(self, src: Path, dst: Path):
        dst.mkdir(parents=True)
        for f in src.iterdir():
            (dst / f.name).write_bytes(f.read_bytes())
        self.bag = dst
        self.mcap = dst / "killed_0.mcap"
        self.digest = _digest(self.mcap)
        scan = scan_bag(self.mcap)
        assert not scan.complete and scan.error
        self.counts = scan.counts
        self.values = [int(m.msg.data[0]) for m in read_bag(self.mcap)]
        assert self.values == list(range(len(self.values))) and len(self.values) > 1000

    def check_intact(self) -> bool:
        """Check the folder still holds every message; True once it is the repaired bag."""
        backups = sorted(self.bag.glob("killed_0.mcap.truncated*"))
        for backup in backups:  # a backup is always the original, byte for byte
            assert _digest(backup) == self.digest, backup.name
        scan = scan_bag(self.mcap)
        if not scan.complete:
            assert _digest(self.mcap) == self.digest, "the original was modified"
            return False
        assert scan.counts == self.counts
        assert [int(m.msg.data[0]) for m in read_bag(self.mcap)] == self.values
        assert len(backups) == 1, "a repaired bag keeps its original"
        return True

    def run(self, kill_at: int = -1, timeout: float = 120.0) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c", CHILD, str(self.bag), str(kill_at)],
                              cwd=REPO_ROOT, env=subprocess_env(), capture_output=True,
                              text=True, timeout=timeout)


def _assert_repaired(original: Original) -> None:
    assert original.check_intact()
    info = load_metadata_file(original.bag)
    assert info["message_count"] == sum(original.counts.values())
    assert [t["message_count"] for t in info["topics_with_message_count"]] == \
        [original.counts[TOPIC]]
    assert not list(original.bag.glob(".*recover.tmp")), "no temporary file is left"


@pytest.mark.slow
def test_killed_at_every_step_then_rerun(killed_bag, tmp_path):
    original = Original(killed_bag, tmp_path / "steps" / "killed")
    # One complete run (on a copy) lists the steps.
    probe = Original(killed_bag, tmp_path / "probe" / "killed")
    steps = probe.run().stdout.split()
    assert steps[-1] == "done" and "replaced" in steps, steps
    steps = steps[:-1]
    assert steps.count("copying") >= 10
    # Kill at each step that is not copying, and at the first, a middle and the last copying.
    copying = [i for i, s in enumerate(steps) if s == "copying"]
    kill_points = sorted({i + 1 for i, s in enumerate(steps) if s != "copying"}
                         | {copying[0] + 1, copying[len(copying) // 2] + 1, copying[-1] + 1})
    for kill_at in kill_points:
        proc = original.run(kill_at)
        assert proc.returncode == -signal.SIGKILL, (kill_at, proc.stderr)
        if original.check_intact():  # killed after the rename: the bag is repaired
            # restart from the killed bag for the remaining kill points
            original = Original(killed_bag, tmp_path / f"steps{kill_at}" / "killed")
    # A run after all these interruptions completes the repair.
    proc = original.run()
    assert proc.returncode == 0, proc.stderr
    _assert_repaired(original)


@pytest.mark.slow
def test_killed_at_random_moments_then_rerun(killed_bag, tmp_path):
    rng = random.Random(14)
    original = Original(killed_bag, tmp_path / "r0" / "killed")
    start = subprocess.run([sys.executable, "-c", "import visionpf_ros.recording"],
                           cwd=REPO_ROOT, env=subprocess_env(), timeout=60)
    assert start.returncode == 0  # warm caches before timing a run
    t0 = time.monotonic()
    assert original.run().returncode == 0
    full = time.monotonic() - t0  # start-up + repair
    _assert_repaired(original)
    kills = attempts = 0
    original = Original(killed_bag, tmp_path / "r1" / "killed")
    while kills < 6:  # six repairs killed at random moments (a load change may let some end)
        attempts += 1
        assert attempts <= 20, f"only {kills} of {attempts - 1} runs were interrupted"
        proc = subprocess.Popen([sys.executable, "-c", CHILD, str(original.bag), "-1"],
                                cwd=REPO_ROOT, env=subprocess_env(), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            proc.wait(timeout=rng.uniform(0.1, 0.9) * full)  # the moment of the kill
        except subprocess.TimeoutExpired:
            proc.kill()
            kills += 1
        proc.communicate(timeout=60)
        if original.check_intact():
            original = Original(killed_bag, tmp_path / f"r{attempts + 1}" / "killed")
    assert original.run().returncode == 0
    _assert_repaired(original)


@pytest.mark.slow
def test_partial_copy_left_by_the_old_repair_is_not_taken_for_the_original(killed_bag,
                                                                           tmp_path):
    """What the old recover_bag left after a kill: the original renamed, a partial rewrite."""
    original = Original(killed_bag, tmp_path / "old" / "killed")
    backup = original.bag / "killed_0.mcap.truncated"
    os.replace(original.mcap, backup)
    repaired = Original(killed_bag, tmp_path / "whole" / "killed")
    assert repaired.run().returncode == 0
    # the first 20 % of a complete rewrite, as a kill during the old rewrite left it
    data = repaired.mcap.read_bytes()
    original.mcap.write_bytes(data[: len(data) // 5])
    partial = scan_bag(original.mcap)
    assert 0 < partial.message_count < sum(original.counts.values())
    scan = recover_bag(original.bag)
    assert scan.complete and scan.counts == original.counts
    assert [int(m.msg.data[0]) for m in read_bag(original.bag)] == original.values
    assert _digest(backup) == original.digest


def test_complete_bag_only_gets_its_metadata_rebuilt(tmp_path):
    bag = tmp_path / "whole"
    with BagWriter(bag) as writer:
        writer.add_topic(TOPIC, "std_msgs/msg/Float64MultiArray")
        for i in range(10):
            writer.write(TOPIC, serialize_message(Float64MultiArray(data=[float(i)])), i)
    before = _digest(bag / "whole_0.mcap")
    (bag / "metadata.yaml").write_text("stale: true\n")
    scan = recover_bag(bag)
    assert scan.complete and scan.counts == {TOPIC: 10}
    assert _digest(bag / "whole_0.mcap") == before
    assert not list(bag.glob("*.truncated*"))
    assert load_metadata_file(bag)["message_count"] == 10
