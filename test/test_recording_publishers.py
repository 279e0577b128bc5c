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
Losses on a topic with several publishers: only what really went missing is counted.

DDS numbers each publisher's samples; the message info names no publisher. A publisher whose
first samples were sent before the recorder matched it must not make those samples count as
lost (issue 31, item 11: 7 "lost" /diagnostics messages that were all in the bag).
"""
from __future__ import annotations

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Int32

from conftest import spin_until
from visionpf_ros.nodes.recorder import RecorderNode
from visionpf_ros.recording import scan_bag
from visionpf_ros.recording.losses import SequenceGaps

TOPIC = "/multi"


def test_a_publisher_seen_late_starts_its_own_stream():
    # two publishers matched; the second's first seen number is 21 (1-20 came before it
    # matched): nothing is lost, then one sample of each goes missing
    gaps = SequenceGaps()
    seen = [5, 21, 6, 22, 8, 23, 9, 25]
    assert [gaps.observe(s, lambda: 2) for s in seen] == [0, 0, 0, 0, 1, 0, 0, 1]
    # without knowing the publishers, the late one's unsent numbers looked lost
    unaware = SequenceGaps()
    assert sum(unaware.observe(s) for s in seen) > 2


def test_one_publisher_keeps_counting_its_gaps():
    gaps = SequenceGaps()
    assert [gaps.observe(s, lambda: 1) for s in (41, 42, 45, 46)] == [0, 0, 2, 0]


def test_recorder_counts_no_loss_for_publishers_that_started_before_it(ros_context, tmp_path):
    executor = SingleThreadedExecutor(context=ros_context)
    talkers = [rclpy.create_node(f"talker_{i}", context=ros_context) for i in range(2)]
    publishers = [t.create_publisher(Int32, TOPIC, 100) for t in talkers]
    for i in range(20):  # numbered, but sent before anyone listens
        publishers[0].publish(Int32(data=i))
    recorder = RecorderNode(context=ros_context, count_sequence_gaps=True,
                            parameter_overrides=[Parameter("bag_dir", value=str(tmp_path / "b")),
                                                 Parameter("topics", value=[TOPIC])])
    for node in (recorder, *talkers):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: all(p.get_subscription_count() >= 1
                                                for p in publishers)), "never matched"
        sent = 0
        for i in range(10):  # each round: the fresh publisher (1, 2, ...), then the other (21..)
            for publisher in (publishers[1], publishers[0]):
                publisher.publish(Int32(data=i))
                sent += 1
                assert spin_until(executor,
                                  lambda: recorder.writer.messages_received >= sent), sent
        recorder.close()
        assert recorder.losses().get(TOPIC, {}) in ({}, {"sequence_gap": 0})
        assert scan_bag(tmp_path / "b").counts == {TOPIC: 20}
    finally:
        executor.shutdown()
        for node in (recorder, *talkers):
            node.destroy_node()
