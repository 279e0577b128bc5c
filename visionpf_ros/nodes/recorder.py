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
recorder: record topics into a rosbag2 MCAP bag (``ros2 run visionpf_ros recorder``).

A thin shell over ``recording.RecorderSession`` (the bag, losses, what to log) and
``recording.policy`` (which topics, which QoS, polled every ``discovery_period`` wall
seconds): raw subscriptions hand the CDR bytes, stamped with the node clock, to the session.
``ready`` / ``unmatched_topics()`` tell a system when to start. See docs/recording.md.
"""
from __future__ import annotations

import importlib
import sys
import threading
from functools import partial
from typing import Any, Iterable, Optional

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from visionpf_ros.nodes.diagnostics import NodeDiagnostics, hardware_id, status_name
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.nodes.runner import run_node
from visionpf_ros.recording import BagDirectoryError, full_type_name, policy
from visionpf_ros.recording.config import (RESYNC_PARAMETERS, RecorderConfig, open_bag,
                                           recorder_parameters)
from visionpf_ros.recording.session import RecorderSession, log_line


def message_class(type_name: str) -> type:
    """``pkg/msg/Type`` -> the generated Python class (needed for the type support only)."""
    pkg, _, name = full_type_name(type_name).split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class RecorderNode(Node):
    """Records ``topics`` (or every topic with ``all_topics``) into ``bag_dir``."""

    def __init__(self, node_name: str = "recorder", *, count_sequence_gaps: bool = False,
                 **node_kwargs: Any):
        """``count_sequence_gaps``: take message info (rclpy 7.1's EventsExecutor cannot)."""
        super().__init__(node_name, **node_kwargs)
        self._with_info = bool(count_sequence_gaps)
        self._params = NodeParameters(self, recorder_parameters(self.resolve_topic_name),
                                      self._on_change)
        config = self._params.config
        self._subs: dict[str, tuple[Any, policy.Subscribed]] = {}
        self._closed = self._context_down = False
        self._close_lock = threading.Lock()
        # one clock stamps every message: keep its log time monotonic across clock jumps
        self.session = RecorderSession(lambda on_warning: open_bag(
            config, self._params.values, self.get_name(), on_warning=on_warning,
            monotonic_log_time=True), self._log, config)
        self.writer = self.session.writer
        self._diagnostics = NodeDiagnostics(self, lambda now: [self.session.status(
            now, status_name(self, "recording"), len(self._subs), self._closed,
            hardware_id(self))])
        self._discovery_timer = self._make_discovery_timer(config)
        self.context.on_shutdown(self._on_context_shutdown)
        self._sync_subscriptions()
        self.get_logger().info(f"recording into {self.writer.mcap_path.resolve()} "
                               f"({config.compression}, chunks of {config.chunk_size} B)")

    def _make_discovery_timer(self, config: RecorderConfig) -> Any:  # wall: /clock may be absent
        return self.create_timer(config.discovery_period, self._sync_subscriptions,
                                 clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_change(self, config: RecorderConfig, changed: frozenset[str]) -> None:
        self.session.apply(config)  # qos_depth: for new subscriptions; the rest is read-only
        if "discovery_period" in changed:
            self.destroy_timer(self._discovery_timer)
            self._discovery_timer = self._make_discovery_timer(config)
        if changed & RESYNC_PARAMETERS:
            self._sync_subscriptions()

    def _offered(self, topic: str) -> list[dict[str, Any]]:
        return [policy.offered_qos(i.qos_profile)
                for i in self.get_publishers_info_by_topic(topic)]

    def _sync_subscriptions(self) -> None:
        if self._closed:
            return
        self.session.tick(self.unmatched_topics(), list(self._subs), self.count_publishers)
        if self.session.stopped_on_failure:  # nothing can be written any more
            for sub, _ in self._subs.values():
                self.destroy_subscription(sub)
            self._subs.clear()
            return
        config = self._params.config
        try:
            steps = policy.plan(config, self.resolve_topic_name,
                                dict(self.get_topic_names_and_types()),
                                {topic: state for topic, (_, state) in self._subs.items()},
                                self._offered)
        except Exception as exc:  # noqa: BLE001 - e.g. during shutdown
            self.get_logger().warning(f"graph query failed: {exc}", throttle_duration_sec=2.0)
            return
        self.session.sync(steps, self._subs, partial(self._subscribe, depth=config.qos_depth),
                          lambda topic: self.destroy_subscription(self._subs.pop(topic)[0]))

    def _subscribe(self, step: policy.Step, depth: int) -> None:
        topic, type_name = step.topic, step.type_name
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy[step.reliability.upper()],
                         durability=DurabilityPolicy[step.durability.upper()])
        events = SubscriptionEventCallbacks(message_lost=partial(self._on_lost, topic))
        callback = (partial(self._on_message, topic, type_name) if self._with_info
                    else lambda data: self._on_message(topic, type_name, data, None))
        try:
            sub = self.create_subscription(message_class(type_name), topic, callback, qos,
                                           raw=True, event_callbacks=events)
        except Exception as exc:  # noqa: BLE001 - a missing message package stops no other
            self.get_logger().error(f"cannot record {topic} ({type_name}): {exc}",
                                    throttle_duration_sec=10.0)
            return
        self._subs[topic] = (sub, policy.Subscribed(type_name, step.reliability))
        self.get_logger().info(f"recording {topic} [{type_name}] "
                               f"({step.reliability}, {step.durability}, depth {depth})")

    def _on_lost(self, topic: str, info: Any) -> None:  # dropped before it reached us
        self.session.middleware_lost(topic, info.total_count)

    def _on_message(self, topic: str, type_name: str, data: bytes, info: Any) -> None:
        if not self._closed:
            sub = self._subs.get(topic)  # gone only while its subscription is being replaced
            self.session.message(topic, type_name, data, info, self.get_clock().now().nanoseconds,
                                 self._offered, sub and sub[0].get_publisher_count)

    @property
    def failed(self) -> bool:
        """Tell whether the bag could not be written completely (disk full, I/O error)."""
        return self.session.failed

    def losses(self) -> dict[str, dict[str, int]]:
        """Return messages dropped so far: topic -> reason -> count."""
        return self.writer.losses()

    def unmatched_topics(self, topics_: Optional[Iterable[str]] = None) -> list[str]:
        """List topics (recorded or given) that have no subscription with a publisher yet."""
        names = [self.resolve_topic_name(t)
                 for t in (self._params.config.topics if topics_ is None else topics_) if t]
        return policy.unmatched(names, {t: s.get_publisher_count()
                                        for t, (s, _) in self._subs.items()}, topics_ is None)

    def unmatched_publishers(self) -> list[str]:
        """List recorded topics whose subscription matched fewer publishers than the graph has."""
        return [name for name, (sub, _) in self._subs.items()
                if sub.get_publisher_count() < self.count_publishers(name)]

    @property
    def ready(self) -> bool:
        """Every recorded topic matched a publisher: messages sent from now on are recorded."""
        return not self._closed and not self.failed and not self.unmatched_topics()

    def close(self) -> None:
        """Stop recording and finish the bag; idempotent, a second caller waits for the first."""
        with self._close_lock:
            if not self._closed:
                self._closed = True
                self.session.close(list(self._subs))

    def _on_context_shutdown(self) -> None:  # inside Context.shutdown(): no context.ok()
        self._context_down = True
        self.close()

    def _log(self, level: str, text: str) -> None:  # rosout, or stderr once it is gone
        log_line(None if self._context_down or not self.context.ok() else self.get_logger(),
                 level, text)

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Record until Ctrl-C or SIGTERM; 1 if the bag could not be written (run_node: signals)."""
    made: list[RecorderNode] = []  # its own executor passes message info: gaps are counted
    code = run_node(lambda: made.append(RecorderNode(count_sequence_gaps=True)) or made[-1],
                    "recorder", args, configuration_errors=(FileExistsError, BagDirectoryError))
    return 1 if code == 0 and made and made[0].failed else code


if __name__ == "__main__":
    sys.exit(main())
