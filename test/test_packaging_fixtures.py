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

"""The shared conftest fixtures deliver a working, isolated rclpy set-up."""
from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

from _polling import poll
from conftest import initialised_context, make_executor
from visionpf_ros.bringup.domains import DOMAINS, claim_ros_domain, domain_lock_path


def test_dds_isolation_defaults_are_set() -> None:
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    assert 0 <= int(os.environ["ROS_DOMAIN_ID"]) <= 232  # chosen here (1..100) or given


def hold(path: Path):
    handle = open(path, "w")
    fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    return handle


def test_claimed_domain_is_locked_until_released(tmp_path: Path) -> None:
    domain, handle = claim_ros_domain(tmp_path)
    try:
        assert domain in DOMAINS and handle is not None
        with pytest.raises(BlockingIOError, match="Resource temporarily unavailable"):
            hold(domain_lock_path(domain, tmp_path))  # another run cannot take it
        other, other_handle = claim_ros_domain(tmp_path)
        assert other != domain
        other_handle.close()
    finally:
        handle.close()
    hold(domain_lock_path(domain, tmp_path)).close()  # free again once the holder is gone


def test_claim_finds_the_last_free_domain_and_reports_none_free(tmp_path: Path) -> None:
    free = 37
    held = [hold(domain_lock_path(d, tmp_path)) for d in DOMAINS if d != free]
    try:
        domain, handle = claim_ros_domain(tmp_path)
        assert (domain, handle is not None) == (free, True)
        shared, none = claim_ros_domain(tmp_path)  # now every domain is held
        assert shared in DOMAINS and none is None
        handle.close()
    finally:
        for h in held:
            h.close()


def test_ros_context_and_executor_carry_messages(ros_context, ros_executor) -> None:
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import String

    assert ros_context.ok()
    assert ros_context is not rclpy.utilities.get_default_context()
    node = Node("fixture_probe", context=ros_context)
    received: list[str] = []
    node.create_subscription(String, "fixture_probe", lambda m: received.append(m.data), 10)
    publisher = node.create_publisher(String, "fixture_probe", 10)
    ros_executor.add_node(node)

    def publish_and_spin() -> None:
        publisher.publish(String(data="hello"))
        ros_executor.spin_once(timeout_sec=0.05)
    assert poll(lambda: received, 10.0, spin=publish_and_spin, period=0.0)
    assert received[0] == "hello"


def test_context_is_shut_down_on_exit_and_on_error() -> None:
    """
    What both context fixtures are made of.

    Init on entry, shutdown on exit, also when the test fails.
    """
    with initialised_context() as context:
        assert context.ok()
    assert not context.ok()
    with pytest.raises(RuntimeError, match="test failed"):
        with initialised_context() as failing:
            raise RuntimeError("test failed")
    assert not failing.ok()


def test_make_executor_binds_the_given_context(ros_module_context) -> None:
    executor = make_executor(ros_module_context)
    try:
        assert executor.context is ros_module_context
    finally:
        executor.shutdown(timeout_sec=1.0)
