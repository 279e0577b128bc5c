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
Publish a node's health as ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``; log it.

The thin ROS side of ``visionpf_ros.core.monitoring.health``: a timer on the steady clock
calls ``collect(now)`` once a second (``now``: the node's clock, sim time under
``use_sim_time``) and publishes what it returns, so that a node whose clock stands still (no
/clock) still says so. ``rqt_robot_monitor``, ``ros2 topic echo /diagnostics`` and
Foxglove's diagnostics panels read it. Nothing here runs on a node's hot path. :class:`Warnings`
logs a node's warnings, rate-limited per kind.
"""
from __future__ import annotations

from typing import Any, Callable, Iterable, Optional, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile

from visionpf_ros import topics
from visionpf_ros.core.monitoring.health import (SinglePublisherWatch, Status, WarningThrottle,
                                                 publishers_status)

PERIOD = 1.0  # [s] of the steady clock between two DiagnosticArrays


def status_name(node: Node, task: str) -> str:
    """``<namespace/>node: task``, diagnostic_updater's naming (unique across namespaces)."""
    return f"{node.get_fully_qualified_name().lstrip('/')}: {task}"


def to_msg(status: Status) -> DiagnosticStatus:
    """One :class:`Status` as a DiagnosticStatus."""
    return DiagnosticStatus(level=bytes([status.level]), name=status.name,
                            message=status.message, hardware_id=status.hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in status.values])


class NodeDiagnostics:
    """
    A publisher and a timer: ``collect(now_seconds)`` -> the statuses to publish.

    ``single_publisher``: a topic that must have one publisher (the command topic): one
    more status, ERROR with several, and a log line when they appear (:class:`OnePublisher`).
    """

    def __init__(self, node: Node, collect: Callable[[float], Sequence[Status]],
                 period: float = PERIOD, single_publisher: Optional[str] = None) -> None:
        self._node = node
        self._collect = collect
        self._one_publisher = None if single_publisher is None else \
            OnePublisher(node, single_publisher)
        self._pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                          QoSProfile(depth=10))
        self._timer = node.create_timer(period, self.publish,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def publish(self) -> None:
        """Collect and publish now (the timer calls this)."""
        now = self._node.get_clock().now()
        try:
            statuses = list(self._collect(now.nanoseconds * 1e-9))
            if self._one_publisher is not None:
                statuses.append(self._one_publisher.status())
        except Exception as exc:  # noqa: BLE001 - a diagnostics bug must not stop the node
            self._node.get_logger().error(f"diagnostics failed: {exc}",
                                          throttle_duration_sec=10.0)
            return
        msg = DiagnosticArray(status=[to_msg(s) for s in statuses])
        msg.header.stamp = now.to_msg()
        self._pub.publish(msg)

    def destroy(self) -> None:
        """Stop the timer and remove the publisher (lifecycle cleanup)."""
        self._node.destroy_timer(self._timer)
        self._node.destroy_publisher(self._pub)


class OnePublisher:
    """Watch the publishers of a topic that must have one; warn once when there are more."""

    def __init__(self, node: Node, topic: str) -> None:
        self._node = node
        self._topic = node.resolve_topic_name(topic)  # namespace and remapping applied
        self._watch = SinglePublisherWatch()

    def status(self) -> Status:
        """Return the topic's status now (and log the line when a second publisher appeared)."""
        publishers = sorted(
            f"{info.node_namespace.rstrip('/')}/{info.node_name}"
            for info in self._node.get_publishers_info_by_topic(self._topic))
        line = self._watch.update(self._topic, publishers)
        if line is not None:
            self._node.get_logger().error(line)
        return publishers_status(status_name(self._node, f"publishers of {self._topic}"),
                                 self._topic, publishers, hardware_id(self._node))


def hardware_id(node: Any) -> str:
    """Return the hardware id of the package's nodes: the node's fully qualified name."""
    return node.get_fully_qualified_name()


class Warnings:
    """A node's warnings, each kind at most once per period (rclpy throttles per call site)."""

    def __init__(self, node: Node, period: float) -> None:
        self._logger = node.get_logger()
        self._throttle = WarningThrottle(period)

    def warn(self, kind: str, text: Optional[str], period: Optional[float] = None) -> None:
        """Log ``text`` (None or '': nothing) unless a warning of ``kind`` went out lately."""
        if text and self._throttle.due(kind, period):
            self._logger.warning(text)

    def notices(self, kind: str, notices: Iterable[Any]) -> None:
        """Log the core's notices as each asks (its text, warning or info, throttled or not)."""
        for notice in notices:
            if not notice.warning:
                self._logger.info(notice.text)
            elif notice.throttled:
                self.warn(kind, notice.text)
            else:
                self._logger.warning(notice.text)
