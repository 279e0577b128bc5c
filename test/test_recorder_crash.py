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
Crash safety: the recorder as a separate process, killed with SIGKILL or stopped with SIGINT.

Also, without ROS, every possible truncation point of a bag reads back as a prefix holding
at least every complete chunk.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from std_msgs.msg import Float64MultiArray

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _polling import exited, poll  # noqa: E402
from _recorder_helpers import (  # noqa: E402
    REPO_ROOT, recorder_command, subprocess_env)

from visionpf_ros.recording import (  # noqa: E402
    BagWriter, load_metadata_file, read_bag, recover_bag, scan_bag)

pytestmark = pytest.mark.slow  # recorder processes killed and stopped mid-recording

TOPIC = "/recorder_test/counter"  # not a package topic: its type comes from graph discovery
FLUSH_PERIOD = 0.2  # [s]


@pytest.fixture
def talker(ros_context):
    node = rclpy.create_node("recorder_crash_talker", context=ros_context)
    pub = node.create_publisher(Float64MultiArray, TOPIC, 1000)
    yield pub
    node.destroy_node()


def _start_recorder(bag_dir: Path) -> subprocess.Popen:
    return subprocess.Popen(
        recorder_command(f"bag_dir:={bag_dir}", f"topics:=[{TOPIC}]", "discovery_period:=0.1",
                         f"flush_period:={FLUSH_PERIOD}", "chunk_size:=4096",
                         "use_sim_time:=false"),
        cwd=REPO_ROOT, env=subprocess_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _wait_subscribed(pub, proc: subprocess.Popen, timeout: float = 20.0) -> None:
    if not poll(lambda: pub.get_subscription_count() >= 1, timeout, period=0.05,
                abort=exited(proc)):
        why = "exited early" if proc.poll() is not None else "never subscribed"
        proc.kill()
        raise AssertionError(f"recorder {why}:\n{proc.communicate()[0].decode()}")
    # The recorder subscribed after it saw this publisher in the graph, so its reader already
    # knows the writer; reliable QoS delivers from here on.


def _publish(pub, start: int, count: int, period: float) -> list[float]:
    """
    Publish data=[i] for i in start..start+count-1 at one per ``period``.

    The period is the scenario's rate, not a wait. Return each publish's monotonic time.
    """
    times = []
    for i in range(start, start + count):
        pub.publish(Float64MultiArray(data=[float(i)]))
        times.append(time.monotonic())
        time.sleep(period)  # paces the publisher (the scenario's rate), not a wait
    return times


def _values(bag_dir: Path) -> list[int]:
    return [int(m.msg.data[0]) for m in read_bag(bag_dir)]


def test_sigkill_loses_at_most_the_last_chunk(tmp_path, talker):
    bag_dir = tmp_path / "killed"
    proc = _start_recorder(bag_dir)
    try:
        _wait_subscribed(talker, proc)
        times = _publish(talker, 0, 400, 0.005)
        killed_at = time.monotonic()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        assert proc.returncode == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

    scan = scan_bag(bag_dir)
    assert not scan.complete, "a killed writer cannot have written the footer"
    values = _values(bag_dir)
    assert values == list(range(len(values))), "recovered messages must be a gap-free prefix"
    # Everything older than one flush period (plus scheduling slack on a loaded machine) is on
    # disk.
    must_have = sum(1 for t in times if t < killed_at - FLUSH_PERIOD - 1.0)
    assert len(values) >= must_have > 0, (len(values), must_have)

    # metadata.yaml was kept up to date while recording: valid, never claiming more than is there.
    info = load_metadata_file(bag_dir)
    assert info["storage_identifier"] == "mcap"
    assert 0 < info["message_count"] <= len(values)

    # recover_bag rewrites a complete file and a matching metadata.yaml (what ros2 bag reindex
    # does).
    recovered = recover_bag(bag_dir)
    assert recovered.complete and recovered.counts == {TOPIC: len(values)}
    assert (bag_dir / "killed_0.mcap.truncated").is_file()
    assert _values(bag_dir) == values
    assert load_metadata_file(bag_dir)["message_count"] == len(values)
    with RosbagsReader(bag_dir) as reader:
        assert reader.message_count == len(values)
        assert [c.msgtype for c in reader.connections] == ["std_msgs/msg/Float64MultiArray"]
    with open(bag_dir / "killed_0.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary().statistics.message_count == len(values)
        names = [m.name for m in reader.iter_metadata()]
    assert names.count("visionpf_ros.run") == 1 and names.count("rosbag2") == 1


def test_sigint_closes_the_bag_cleanly(tmp_path, talker):
    bag_dir = tmp_path / "stopped"
    proc = _start_recorder(bag_dir)
    try:
        _wait_subscribed(talker, proc)
        _publish(talker, 0, 100, 0.002)
        # every message on disk (chunks land within flush_period) before the stop
        poll(lambda: scan_bag(bag_dir).counts.get(TOPIC, 0) >= 100, 20.0, period=0.05,
             abort=exited(proc))
        assert proc.poll() is None, proc.stdout.read().decode()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=15)
        assert proc.returncode == 0, out.decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    scan = scan_bag(bag_dir)
    assert scan.complete and not scan.error
    assert _values(bag_dir) == list(range(100))
    info = load_metadata_file(bag_dir)
    assert info["message_count"] == 100
    assert info["topics_with_message_count"][0]["topic_metadata"]["name"] == TOPIC
    with RosbagsReader(bag_dir) as reader:
        assert reader.message_count == 100


def test_every_truncation_point_reads_back_a_prefix(tmp_path):
    """Cut a finished bag at many offsets: reading never fails and keeps every complete chunk."""
    bag_dir = tmp_path / "whole"
    n = 300
    with BagWriter(bag_dir, chunk_size=2048, compression="lz4") as writer:
        writer.add_topic(TOPIC, "std_msgs/msg/Float64MultiArray")
        for i in range(n):
            writer.write(TOPIC, serialize_message(Float64MultiArray(data=[float(i)] * 8)),
                         1_000 + i)
    mcap_path = bag_dir / "whole_0.mcap"
    with open(mcap_path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) > 5
    data = mcap_path.read_bytes()
    cut_dir = tmp_path / "cut"
    cut_dir.mkdir()
    cut_path = cut_dir / "cut_0.mcap"
    step = max(1, len(data) // 150)
    chunk_ends = [c.chunk_start_offset + c.chunk_length for c in chunks]
    for cut in list(range(0, len(data), step)) + chunk_ends:
        cut_path.write_bytes(data[:cut])
        values = [int(m.msg.data[0]) for m in read_bag(cut_path)]
        assert values == list(range(len(values))), cut
        # Messages of every chunk that ends before the cut survive (the chunk is self-contained).
        complete = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut]
        expected_min = sum(1 for i in range(n)
                           if any(c.message_start_time <= 1_000 + i <= c.message_end_time
                                  for c in complete))
        assert len(values) >= expected_min, (cut, len(values), expected_min)
    shutil.rmtree(cut_dir)
