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
The recorder node under faults.

Full disk, overload, double SIGINT, unusable folder, clock restart, and knowing when every
recorded topic is connected (issue 14, items 2, 3, 9, 10, 11).

The recorder runs as its own process (``python -m visionpf_ros.nodes.recorder``) where the
fault is about the process (signals, exit status, log lines), in this process otherwise.
"""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image
from std_msgs.msg import Float64MultiArray

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _recorder_helpers import REPO_ROOT, recorder_command, subprocess_env  # noqa: E402
from _polling import exited, wait_until  # noqa: E402
from _recording_faults import full_disk, read_only_dir  # noqa: E402
from conftest import spin_until  # noqa: E402

from visionpf_ros.nodes.recorder import RecorderNode  # noqa: E402
from visionpf_ros.recording import (  # noqa: E402
    load_metadata_file, losses_from_metadata, read_bag, read_bag_raw, scan_bag)

TOPIC = "/node_faults/counter"
IMAGES = "/node_faults/image"


class Recorder:
    """A recorder process whose output is collected line by line."""

    def __init__(self, *params: str, preexec: Callable[[], None] | None = None):
        self.proc = subprocess.Popen(recorder_command(*params), cwd=REPO_ROOT,
                                     env=subprocess_env(), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, preexec_fn=preexec)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for(self, pattern: str, timeout: float = 20.0) -> str:
        found: list[str] = []

        def matched() -> bool:
            found[:] = [line for line in list(self.lines) if re.search(pattern, line)][:1]
            return bool(found)

        def ended() -> str | None:
            over = self.proc.poll() is not None and not self._reader.is_alive()
            return "the recorder exited" if over else None
        wait_until(matched, timeout, what=f"a line matching {pattern!r}", abort=ended,
                   detail=lambda: self.output)
        return found[0]

    def stop(self, timeout: float = 20.0) -> int:
        self.proc.send_signal(signal.SIGINT)
        return self.wait(timeout)

    def wait(self, timeout: float = 20.0) -> int:
        try:
            code = self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
        self._reader.join(timeout=5.0)
        return code


@pytest.fixture
def talker(ros_context):
    node = rclpy.create_node("node_faults_talker", context=ros_context)
    yield node
    node.destroy_node()


def _wait_matched(pub, recorder: Recorder, timeout: float = 20.0) -> None:
    wait_until(lambda: pub.get_subscription_count() >= 1, timeout, period=0.02,
               what="the recorder to subscribe", abort=exited(recorder.proc),
               detail=lambda: recorder.output)


@pytest.mark.slow
def test_full_disk_one_error_drops_counted_quick_stop_exit_1(tmp_path, talker):
    pub = talker.create_publisher(Image, IMAGES, 10)
    with full_disk(tmp_path, size=3 << 20) as disk:
        bag = disk.root / "bag"
        recorder = Recorder(f"bag_dir:={bag}", f"topics:=[{IMAGES}]", "discovery_period:=0.1",
                            "flush_period:=0.05", "chunk_size:=65536", "use_sim_time:=false",
                            "compression:=none", "image_format:=raw",  # raw frames fill it
                            preexec=disk.preexec())
        try:
            _wait_matched(pub, recorder)
            rng = np.random.default_rng(2)
            image = Image(height=120, width=160, encoding="mono8", step=160)
            sent = 0

            def publish_next() -> None:
                nonlocal sent
                image.header.frame_id = str(sent)
                image.data = rng.integers(0, 255, 160 * 120, dtype=np.uint8).tobytes()
                pub.publish(image)
                sent += 1
            wait_until(lambda: any("failed" in line for line in recorder.lines), 60.0,
                       spin=publish_next, period=0.002, what="the write failure",
                       detail=lambda: recorder.output)
            error = recorder.wait_for(r"ERROR.*failed: disk full")
            assert str(bag) in error and "exit with status 1" in error
            recorder.wait_for(r"stopped subscribing: nothing can be written")
            for _ in range(200):  # more images after the failure: no new error line each
                pub.publish(image)
            wait_until(lambda: pub.get_subscription_count() == 0, 20.0, period=0.02,
                       what="the recorder to stop subscribing", detail=lambda: recorder.output)
            sigint_at = time.time()  # the log lines are stamped with the system clock
            code = recorder.stop()
            exit_s = time.time() - sigint_at
        finally:
            if recorder.proc.poll() is None:
                recorder.proc.kill()
        assert code == 1, recorder.output
        # The bag is finished within a second of SIGINT; the process then ends once rclpy
        # and Fast DDS are torn down (0.3 s here, a few seconds at a load average of 10).
        closed_s = _log_time(recorder.wait_for(r"closed incomplete")) - sigint_at
        assert 0.0 < closed_s < 1.0, closed_s
        assert exit_s < 5.0, exit_s
        out = recorder.output
        assert len(re.findall(r"failed: disk full", out)) == 1, out
        assert "cannot write" not in out and "Traceback" not in out
        assert re.search(r"dropped before reaching the bag: .*write_failed", out), out
        # Everything written before the disk filled reads back, in order. A frame missing
        # from that prefix can only be one DDS lost on the way under load (the publisher's
        # history is 10 deep), and then the recorder counted it as a sequence gap.
        frames = [int(m.msg.header.frame_id) for m in read_bag(bag)]
        assert len(frames) > 3 and frames == sorted(set(frames))
        info = load_metadata_file(bag)
        assert info["message_count"] == len(frames)
        losses = losses_from_metadata(info)[IMAGES]
        assert losses["write_failed"] > 0
        missing = frames[-1] - frames[0] + 1 - len(frames)
        assert missing <= losses.get("sequence_gap", 0), (missing, losses)


@pytest.mark.slow
def test_overload_losses_are_counted_exactly(tmp_path, talker):
    """A flood into a subscription of depth 5: every message is in the bag or reported."""
    pub = talker.create_publisher(Float64MultiArray, TOPIC, 1000)
    bag = tmp_path / "flood"
    recorder = Recorder(f"bag_dir:={bag}", f"topics:=[{TOPIC}]", "discovery_period:=0.1",
                        "flush_period:=0.05", "use_sim_time:=false", "qos_depth:=5")
    sent = [0]

    def publish() -> None:  # data = [k]: the k-th message of this publisher, from 0
        pub.publish(Float64MultiArray(data=[float(sent[0])]))
        sent[0] += 1

    try:
        _wait_matched(pub, recorder)
        recorder.wait_for(r"all 1 topics connected")
        # the first message on disk: the start of the count
        wait_until(lambda: _values(bag), 20.0, spin=publish, period=0.05,
                   what="a first message on disk", detail=lambda: recorder.output)
        flood_start = sent[0]
        for _ in range(20_000):
            publish()
        flood_end = sent[0]
        wait_until(lambda: max(_values(bag)) >= flood_end, 30.0, spin=publish, period=0.1,
                   what="a message after the flood on disk", detail=lambda: recorder.output)
        recorder.wait_for(r"dropped so far: .*sequence_gap")
        assert recorder.stop() == 0, recorder.output
    finally:
        if recorder.proc.poll() is None:
            recorder.proc.kill()
    values = _values(bag)
    assert values == sorted(set(values)), "in order, no duplicates"
    # Every message between the first and the last recorded one is in the bag or reported.
    missing = (values[-1] - values[0] + 1) - len(values)
    in_flood = sum(1 for v in values if flood_start <= v < flood_end)
    assert in_flood < 20_000 and missing >= 20_000 - in_flood > 0, "the flood overran depth 5"
    reported = losses_from_metadata(load_metadata_file(bag))[TOPIC]
    assert reported == {"sequence_gap": missing}
    line = recorder.wait_for("dropped before reaching the bag")
    assert f"{TOPIC}: {missing} (sequence_gap {missing})" in line


def _log_time(line: str) -> float:
    """Return the system time rcutils stamped on a log line, [s]."""
    found = re.search(r"\[(\d+\.\d+)\]", line)
    assert found, line
    return float(found.group(1))


def _values(bag: Path) -> list[int]:
    try:
        return [int(m.msg.data[0]) for m in read_bag(bag)]
    except FileNotFoundError:
        return []


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.005, 0.03, 0.1])
def test_second_sigint_during_shutdown_changes_nothing(tmp_path, talker, delay):
    pub = talker.create_publisher(Float64MultiArray, TOPIC, 1000)
    bag = tmp_path / "twice"
    recorder = Recorder(f"bag_dir:={bag}", f"topics:=[{TOPIC}]", "discovery_period:=0.1",
                        "use_sim_time:=false")
    try:
        _wait_matched(pub, recorder)
        for i in range(300):
            pub.publish(Float64MultiArray(data=[float(i)]))
        recorder.proc.send_signal(signal.SIGINT)
        if delay:
            try:
                recorder.proc.wait(timeout=delay)
            except subprocess.TimeoutExpired:
                pass
        if recorder.proc.poll() is None:
            recorder.proc.send_signal(signal.SIGINT)  # what ros2 launch forwards
        code = recorder.wait()
    finally:
        if recorder.proc.poll() is None:
            recorder.proc.kill()
    out = recorder.output
    assert code == 0, out
    assert "Traceback" not in out and "KeyboardInterrupt" not in out, out
    scan = scan_bag(bag)
    assert scan.complete
    info = load_metadata_file(bag)
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert counts == scan.counts and info["message_count"] == scan.message_count


@pytest.mark.slow
def test_bag_folder_under_a_file_is_the_usual_one_line_error(tmp_path):
    (tmp_path / "plain").write_text("x")
    recorder = Recorder(f"bag_dir:={tmp_path / 'plain' / 'bag'}", "use_sim_time:=false")
    assert recorder.wait() == 1
    out = recorder.output
    assert "Traceback" not in out, out
    assert re.search(r"bad parameters: cannot record into .*plain/bag: Not a directory", out), out


@pytest.mark.slow
def test_read_only_bag_folder_is_the_usual_one_line_error(tmp_path):
    with read_only_dir(tmp_path) as ro:
        if ro is None:
            pytest.skip("root without mount: no read-only folder to test")
        recorder = Recorder(f"bag_dir:={ro / 'bag'}", "use_sim_time:=false")
        assert recorder.wait() == 1
    out = recorder.output
    assert "Traceback" not in out, out
    assert re.search(r"bad parameters: cannot record into .*bag: "
                     r"(Read-only file system|Permission denied)", out), out


@pytest.fixture
def system(ros_context):
    executor = SingleThreadedExecutor(context=ros_context)
    nodes = []

    def add(node):
        nodes.append(node)
        executor.add_node(node)
        return node
    yield ros_context, executor, add
    for node in reversed(nodes):
        node.destroy_node()


def test_ready_once_every_recorded_topic_has_a_publisher(tmp_path, system):
    context, executor, add = system
    recorder = add(RecorderNode(context=context, parameter_overrides=[
        Parameter("bag_dir", value=str(tmp_path / "ready")),
        Parameter("topics", value=["/ready/a", "/ready/b"]),
        Parameter("discovery_period", value=0.05), Parameter("use_sim_time", value=False)]))
    talker = add(rclpy.create_node("ready_talker", context=context))
    assert not recorder.ready
    assert recorder.unmatched_topics() == ["/ready/a", "/ready/b"]
    talker.create_publisher(Float64MultiArray, "/ready/a", 10)
    assert spin_until(executor, lambda: recorder.unmatched_topics() == ["/ready/b"], 10.0)
    assert not recorder.ready
    assert recorder.unmatched_topics(["/ready/a"]) == []  # a subset the system waits for
    talker.create_publisher(Float64MultiArray, "/ready/b", 10)
    assert spin_until(executor, lambda: recorder.ready, 10.0)
    assert recorder.unmatched_topics() == []


@pytest.mark.slow
def test_ready_is_logged_by_the_process(tmp_path, talker):
    recorder = Recorder(f"bag_dir:={tmp_path / 'logged'}", f"topics:=[{TOPIC}]",
                        "discovery_period:=0.05", "use_sim_time:=false")
    try:
        recorder.wait_for(r"recording into")
        assert not any("topics connected" in line for line in recorder.lines)
        talker.create_publisher(Float64MultiArray, TOPIC, 10)
        recorder.wait_for(r"all 1 topics connected")
        assert recorder.stop() == 0
    finally:
        if recorder.proc.poll() is None:
            recorder.proc.kill()


@pytest.mark.slow
def test_connected_names_a_listed_topic_that_nothing_publishes(tmp_path, talker):
    silent = "/node_faults/switched_off"  # e.g. the detector's debug image while it is off
    recorder = Recorder(f"bag_dir:={tmp_path / 'silent'}", f"topics:=[{TOPIC}, {silent}]",
                        "discovery_period:=0.05", "use_sim_time:=false")
    try:
        recorder.wait_for(r"recording into")
        talker.create_publisher(Float64MultiArray, TOPIC, 10)
        recorder.wait_for(r"all 1 published topics connected \(nothing publishes "
                          + re.escape(silent) + r" yet\)")
        talker.create_publisher(Float64MultiArray, silent, 10)
        recorder.wait_for(r"all 2 topics connected")
        assert recorder.stop() == 0
    finally:
        if recorder.proc.poll() is None:
            recorder.proc.kill()


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def test_simulator_restart_keeps_log_time_monotonic(tmp_path, system):
    context, executor, add = system
    bag = tmp_path / "restart"
    recorder = add(RecorderNode(context=context, parameter_overrides=[
        Parameter("bag_dir", value=str(bag)), Parameter("topics", value=[TOPIC]),
        Parameter("discovery_period", value=0.05), Parameter("use_sim_time", value=True)]))
    sim = add(rclpy.create_node("restart_sim", context=context))
    clock = sim.create_publisher(Clock, "/clock", 10)
    pub = sim.create_publisher(Float64MultiArray, TOPIC, 10)
    assert spin_until(executor, lambda: recorder.ready, 10.0)
    assert spin_until(executor, lambda: clock.get_subscription_count() > 0, 10.0)
    first = [1_000_000_000 * k for k in (1, 2, 3, 4)]
    second = [500_000_000 * k for k in (1, 2, 3)]  # the simulator restarted at 0
    for i, t in enumerate(first + second):
        clock.publish(Clock(clock=_stamp(t)))
        assert spin_until(executor, lambda: recorder.get_clock().now().nanoseconds == t, 10.0)
        pub.publish(Float64MultiArray(data=[float(i)]))
        assert spin_until(executor, lambda: recorder.writer.messages_received == i + 1, 10.0)
    recorder.close()
    messages = list(read_bag_raw(bag))
    log = [m.log_time_ns for m in messages]
    assert [m.publish_time_ns for m in messages] == first + second  # the clock's own stamps
    assert log == first + [4_000_000_000 + 500_000_000 * k for k in (0, 1, 2)]
    assert all(b >= a for a, b in zip(log, log[1:]))
    # the one jump, written down in the bag's metadata
    jumps = yaml.safe_load(load_metadata_file(bag)["custom_data"]["visionpf_ros.clock_jumps"])
    assert jumps == [{"log_time_ns": 4_000_000_000, "clock_before_ns": 4_000_000_000,
                      "clock_after_ns": 500_000_000}]
