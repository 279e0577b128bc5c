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
A full disk: one clear error, drops counted, close() at once, everything before readable.

Issue 14, item 2: after the writer thread died on ENOSPC, ``BagWriter.close()`` waited 30 s on a
request that thread never served, and every later message logged "cannot write" again. The
disk is a real 2 MiB tmpfs when the test may mount one, else a file-size limit (see
_recording_faults.py). The recorder node on a full disk is in test_recording_node_faults.py.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _recorder_helpers import REPO_ROOT, subprocess_env  # noqa: E402
from _recording_faults import full_disk, read_only_dir  # noqa: E402

from visionpf_ros.recording import (BagDirectoryError, BagWriter, load_metadata_file,  # noqa: E402
                                    read_bag, recover_bag, scan_bag)
from visionpf_ros.recording.bag_metadata import losses_from_metadata  # noqa: E402

TOPIC = "/full/counter"

# Writes ~8 KiB incompressible messages (data[0] = index) until the writer fails, then 200 more
# (at once: dropping after the failure never blocks).
CHILD = """
import json, sys, time
import numpy as np
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray
from visionpf_ros.recording import BagWriter, BagWriteError
warnings = []
writer = BagWriter(sys.argv[1], chunk_size=32 * 1024, flush_period=float(sys.argv[3]),
                   on_warning=warnings.append)
writer.add_topic(sys.argv[2], "std_msgs/msg/Float64MultiArray")
rng = np.random.default_rng(0)
sent = accepted = 0
def send():
    global sent, accepted
    data = [float(sent)] + list(rng.normal(size=1000))
    accepted += writer.write(sys.argv[2], serialize_message(Float64MultiArray(data=data)), sent)
    sent += 1
deadline = time.monotonic() + 60.0
while not writer.failed and time.monotonic() < deadline:
    # a producer the writer keeps up with (this test is the full disk; a full queue, whose
    # warning would come first when the writer thread is scheduled out, is tested apart)
    if writer.queued_bytes > writer.max_queue_bytes // 4:
        time.sleep(0.001)
        continue
    send()
failed_at = sent
t0 = time.monotonic()
for _ in range(200):
    send()
after_failure_s = time.monotonic() - t0
t0 = time.monotonic()
try:
    writer.close()
    error = ""
except BagWriteError as exc:
    error = str(exc)
print(json.dumps({"warnings": warnings, "sent": sent, "failed_at": failed_at, "error": error,
                  "close_s": time.monotonic() - t0, "after_failure_s": after_failure_s,
                  "losses": writer.losses(), "accepted": accepted}))
"""


# 0.05 s: chunks are also cut by time; 600 s: only by the mcap library's size limit, so the
# disk fills inside the library's own cut (in the add_message of the message that passes it).
@pytest.mark.slow
@pytest.mark.parametrize("flush_period", [0.05, 600.0])
def test_full_disk_is_one_clear_error_and_keeps_what_was_written(tmp_path, flush_period):
    with full_disk(tmp_path) as disk:
        bag = disk.root / "bag"
        proc = subprocess.run([sys.executable, "-c", CHILD, str(bag), TOPIC, str(flush_period)],
                              cwd=REPO_ROOT,
                              env=subprocess_env(), capture_output=True, text=True, timeout=120,
                              preexec_fn=disk.preexec())
        assert proc.returncode == 0, proc.stderr
        out = json.loads(proc.stdout.strip().splitlines()[-1])
        assert out["failed_at"] < out["sent"], f"the writer never failed ({disk.kind})"

        # One warning, saying what happened; close() at once, with the reason.
        assert len(out["warnings"]) == 1, out["warnings"]
        assert "disk full" in out["warnings"][0] and str(bag) in out["warnings"][0]
        assert out["close_s"] < 1.0
        assert "disk full" in out["error"]
        assert out["after_failure_s"] < 1.0  # dropping never blocks the caller

        # Everything written before the disk filled reads back: a gap-free prefix.
        values = [int(m.msg.data[0]) for m in read_bag(bag)]
        assert len(values) > 10 and values == list(range(len(values)))
        assert not scan_bag(bag).complete
        # Whatever is not in the file is counted, per topic.
        assert out["losses"] == {TOPIC: {"write_failed": out["sent"] - len(values)}}
        info = load_metadata_file(bag)
        assert info["message_count"] == len(values)  # the file was cut back to its last chunk
        on_disk = losses_from_metadata(info)[TOPIC]["write_failed"]
        assert 0 < on_disk <= out["losses"][TOPIC]["write_failed"]

        if disk.mounted:  # no room for a repaired copy: the repair fails and keeps the input
            before = (bag / "bag_0.mcap").read_bytes()
            with pytest.raises(OSError, match="No space left"):
                recover_bag(bag)
            assert (bag / "bag_0.mcap").read_bytes() == before
            assert not list(bag.glob(".*recover.tmp"))
            (tmp_path / "copy").mkdir()
            for f in bag.iterdir():
                (tmp_path / "copy" / f.name).write_bytes(f.read_bytes())
            bag = tmp_path / "copy"
    scan = recover_bag(bag)  # with room again: a complete bag of the same messages
    assert scan.complete and scan.counts == {TOPIC: len(values)}


def test_bag_folder_under_a_regular_file_is_one_clear_error(tmp_path):
    (tmp_path / "plain").write_text("not a folder")
    with pytest.raises(BagDirectoryError, match="cannot record into .*plain/bag: Not a directory"):
        BagWriter(tmp_path / "plain" / "bag")
    with pytest.raises(BagDirectoryError, match="plain: .*not a directory"):
        BagWriter(tmp_path / "plain")


def test_read_only_bag_folder_is_one_clear_error(tmp_path):
    with read_only_dir(tmp_path) as ro:
        if ro is None:
            pytest.skip("root without mount: no read-only folder to test")
        with pytest.raises(BagDirectoryError,
                           match=r"cannot record into .*bag: (Read-only file system|Permission)"):
            BagWriter(ro / "bag")
