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
Shutdown: metadata.yaml always agrees with the MCAP; repeated interrupts do not abort close.

Issue 14, item 11: the writer thread was killed between finishing the MCAP and writing the
metadata (8774 messages in the file, 8596 in metadata.yaml), and a second SIGINT during
shutdown raised KeyboardInterrupt inside ``BagWriter.close``. The recorder process under a
double SIGINT is tested in test_recording_node_faults.py.
"""
from __future__ import annotations

import _thread
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _recorder_helpers import REPO_ROOT, subprocess_env  # noqa: E402

from visionpf_ros.recording import (  # noqa: E402
    BagWriter, bag_metadata, load_metadata_file, recover_bag, scan_bag)

TOPIC = "/shutdown/counter"

# A writer process killed (SIGKILL) at the moment the MCAP is declared finished.
CHILD = """
import os, signal, sys
import mcap.writer
from visionpf_ros.recording import BagWriter
def killed(self, *args, **kwargs):
    os.kill(os.getpid(), signal.SIGKILL)
mcap.writer.Writer.finish = killed
writer = BagWriter(sys.argv[1], chunk_size=4096)
writer.add_topic(sys.argv[2], "std_msgs/msg/Float64MultiArray")
for i in range(5000):
    writer.write(sys.argv[2], bytes(40), i)
writer.close()
"""


def test_metadata_is_final_before_the_mcap_is_finished(tmp_path):
    bag = tmp_path / "bag"
    proc = subprocess.run([sys.executable, "-c", CHILD, str(bag), TOPIC], cwd=REPO_ROOT,
                          env=subprocess_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    scan = scan_bag(bag)
    assert not scan.complete and scan.counts == {TOPIC: 5000}
    info = load_metadata_file(bag)
    assert info["message_count"] == 5000, "metadata.yaml agrees with the file's messages"
    assert info["duration"]["nanoseconds"] == 4999
    assert recover_bag(bag).complete


@pytest.mark.slow
def test_metadata_agrees_with_a_finished_bag_whatever_the_kill_moment(tmp_path):
    """
    SIGKILL a writer at many moments around its close.

    a file with a footer always has a metadata.yaml with its exact counts; one without never
    has more than the file.
    """
    script = CHILD.replace("mcap.writer.Writer.finish = killed\n",
                           "print('closing', flush=True)\n")
    script = script.replace("writer.close()", "print('closing', flush=True)\nwriter.close()")

    def start(bag: Path) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, "-c", script, str(bag), TOPIC], cwd=REPO_ROOT,
                                env=subprocess_env(), stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "closing"  # writing
        assert proc.stdout.readline().strip() == "closing"  # close() called
        return proc

    t0 = time.monotonic()
    start(tmp_path / "whole").communicate(timeout=60)
    close_s = time.monotonic() - t0  # close + interpreter exit, unkilled
    finished = 0
    for k in range(12):
        bag = tmp_path / f"bag{k}"
        proc = start(bag)
        try:
            proc.wait(timeout=close_s * k / 10)  # then the kill, later each time
        except subprocess.TimeoutExpired:
            proc.kill()
        proc.communicate(timeout=60)
        scan = scan_bag(bag)
        info = load_metadata_file(bag)
        counts = {t["topic_metadata"]["name"]: t["message_count"]
                  for t in info["topics_with_message_count"]}
        if scan.complete:
            finished += 1
            assert counts == scan.counts == {TOPIC: 5000}
        else:
            assert all(n <= scan.counts.get(t, 0) for t, n in counts.items())
    assert finished >= 1


def test_interrupts_during_close_are_held_until_the_bag_is_finished(tmp_path, monkeypatch):
    """
    Three SIGINTs (KeyboardInterrupt in the main thread) while the writer finishes the bag.

    close() still finishes it, then raises one KeyboardInterrupt.
    """
    writer = BagWriter(tmp_path / "bag", chunk_size=4096, compression="zstd")
    writer.add_topic(TOPIC, "std_msgs/msg/Float64MultiArray")
    for i in range(20_000):
        writer.write(TOPIC, bytes(i % 251 for _ in range(48)), i)
    write_metadata = bag_metadata.write_metadata_file
    sent = []

    def interrupting_write(*args, **kwargs):
        # In the writer thread, while close() waits: every interrupt lands inside close().
        if writer.closed and not sent:
            for _ in range(3):
                _thread.interrupt_main()
                sent.append(time.monotonic())
                time.sleep(0.05)  # the main thread takes each one while it waits
        return write_metadata(*args, **kwargs)

    monkeypatch.setattr(bag_metadata, "write_metadata_file", interrupting_write)
    # interrupt_main() calls SIGINT's Python handler: Python's own here, whatever an earlier
    # test of this process left installed
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt, match=r"^$"):
            writer.close()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert len(sent) == 3
    scan = scan_bag(tmp_path / "bag")
    assert scan.complete and scan.counts == {TOPIC: 20_000}
    assert load_metadata_file(tmp_path / "bag")["message_count"] == 20_000
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == 20_000
    writer.close()  # idempotent


def test_close_twice_and_from_two_threads(tmp_path):
    writer = BagWriter(tmp_path / "bag")
    writer.add_topic(TOPIC, "std_msgs/msg/Float64MultiArray")
    writer.write(TOPIC, bytes(40), 1)
    other = threading.Thread(target=writer.close)
    other.start()
    writer.close()
    other.join()
    writer.close()
    assert scan_bag(tmp_path / "bag").complete
    assert json.loads(json.dumps(load_metadata_file(tmp_path / "bag")))["message_count"] == 1
