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

"""``runner.spin_until`` with a ``wake`` Future: the executor's own loop between checks."""
from __future__ import annotations

import pytest
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray

from visionpf_ros.nodes.runner import EXECUTORS, make_executor, spin_until

ROUND_TRIPS = 300


@pytest.mark.parametrize("kind", EXECUTORS)
def test_a_wake_future_ends_the_spin_after_its_events(ros_context, kind: str) -> None:
    """A ping-pong of two nodes runs to its end inside the bursts; the future ends the spin."""
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    ping, pong = Node("ping", context=ros_context), Node("pong", context=ros_context)
    to_pong = ping.create_publisher(Float64MultiArray, "wake_ping", qos)
    to_ping = pong.create_publisher(Float64MultiArray, "wake_pong", qos)
    finished, trips, seen_after = Future(), [0], []

    def on_pong(msg: Float64MultiArray) -> None:
        if finished.done():
            seen_after.append(msg)
            return
        trips[0] += 1
        if trips[0] == ROUND_TRIPS:
            finished.set_result(True)
        to_pong.publish(Float64MultiArray(data=[float(trips[0])]))

    pong.create_subscription(Float64MultiArray, "wake_ping", to_ping.publish, qos)
    ping.create_subscription(Float64MultiArray, "wake_pong", on_pong, qos)
    executor = make_executor(kind, ros_context)
    executor.add_node(ping)
    executor.add_node(pong)
    try:
        assert spin_until(executor, lambda: to_pong.get_subscription_count() == 1
                          and to_ping.get_subscription_count() == 1, timeout=10.0,
                          context=ros_context)
        to_pong.publish(Float64MultiArray(data=[0.0]))
        spins = []
        assert spin_until(executor, lambda: trips[0] == ROUND_TRIPS, timeout=60.0,
                          context=ros_context, on_spin=lambda: spins.append(trips[0]),
                          wake=finished)
        assert finished.done() and trips[0] == ROUND_TRIPS
        # the round trips ran inside far fewer returns to Python than events (2 per trip)
        assert len(spins) < ROUND_TRIPS
    finally:
        executor.shutdown(timeout_sec=1.0)
        ping.destroy_node()
        pong.destroy_node()


@pytest.mark.parametrize("kind", EXECUTORS)
def test_a_wake_future_that_never_completes_ends_at_the_timeout(ros_context,
                                                                kind: str) -> None:
    node = Node("idle", context=ros_context)
    executor = make_executor(kind, ros_context)
    executor.add_node(node)
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(1))
    try:
        assert not spin_until(executor, lambda: False, timeout=0.5, context=ros_context,
                              wake=Future())
        assert ticks  # the timer ran inside the bursts
        assert spin_until(executor, lambda: len(ticks) > 3, timeout=10.0, context=ros_context,
                          wake=Future())  # done() is still checked between bursts
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()


@pytest.mark.parametrize("kind", EXECUTORS)
def test_done_is_looked_at_while_events_keep_coming(ros_context, kind: str) -> None:
    """A stop (a signal's flag, a deadline) must not wait for ``wake``: lockstep never idles."""
    cap = 50_000  # the ping-pong stops here: reaching it means done() was not looked at
    node = Node("busy", context=ros_context)
    publisher = node.create_publisher(Float64MultiArray, "wake_busy", 10)
    trips = [0]

    def on_message(msg: Float64MultiArray) -> None:
        trips[0] += 1
        if trips[0] < cap:
            publisher.publish(msg)

    node.create_subscription(Float64MultiArray, "wake_busy", on_message, 10)
    executor = make_executor(kind, ros_context)
    executor.add_node(node)
    try:
        assert spin_until(executor, lambda: publisher.get_subscription_count() == 1,
                          timeout=10.0, context=ros_context)
        publisher.publish(Float64MultiArray(data=[1.0]))
        assert spin_until(executor, lambda: trips[0] >= 100, timeout=120.0,
                          context=ros_context, wake=Future())
        assert trips[0] < cap
        assert not list(node.timers)  # the bursts' timer is gone with the spin
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
