"""The shared conftest fixtures deliver a working, isolated rclpy set-up."""
from __future__ import annotations

import os
import time

import pytest

from conftest import make_executor

_contexts_seen: list = []


def test_dds_isolation_defaults_are_set() -> None:
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    assert 0 <= int(os.environ["ROS_DOMAIN_ID"]) <= 232


def test_ros_context_and_executor_carry_messages(ros_context, ros_executor) -> None:
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import String

    assert ros_context.ok()
    assert ros_context is not rclpy.utilities.get_default_context()
    _contexts_seen.append(ros_context)
    node = Node("fixture_probe", context=ros_context)
    received: list[str] = []
    node.create_subscription(String, "fixture_probe", lambda m: received.append(m.data), 10)
    publisher = node.create_publisher(String, "fixture_probe", 10)
    ros_executor.add_node(node)
    deadline = time.monotonic() + 10.0
    while not received and time.monotonic() < deadline:
        publisher.publish(String(data="hello"))
        ros_executor.spin_once(timeout_sec=0.05)
    assert received and received[0] == "hello"


def test_previous_context_was_shut_down() -> None:
    if not _contexts_seen:
        pytest.skip("runs after test_ros_context_and_executor_carry_messages")
    assert not _contexts_seen[0].ok()


def test_make_executor_binds_the_given_context(ros_module_context) -> None:
    executor = make_executor(ros_module_context)
    try:
        assert executor.context is ros_module_context
    finally:
        executor.shutdown(timeout_sec=1.0)
