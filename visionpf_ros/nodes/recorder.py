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

A thin shell over ``visionpf_ros.recording.BagWriter``: raw subscriptions hand the serialized
CDR bytes, stamped with the node clock (sim time when ``use_sim_time``), to the writer thread.
Every ``discovery_period`` wall seconds the graph is polled and
``visionpf_ros.recording.policy`` says which topics to (re-)subscribe with which QoS, like
``ros2 bag record``; the package's own topics are subscribed at once. SIGINT / shutdown closes
the bag cleanly (repeated signals change nothing); see docs/recording.md for the parameters
and the reliability guarantees.

What is lost is counted per topic (gaps in the publishers' sequence numbers, a full writer
queue, a failed disk), logged when it starts and every ``LOSS_LOG_PERIOD`` s while it grows,
stored in the bag's metadata and summed up at close. ``ready`` / ``unmatched_topics()`` say
whether every recorded topic has a publisher matched, so a system can wait before it starts.
"""
from __future__ import annotations

import importlib
import os
import sys
import threading
import time
from functools import partial
from typing import Any, Iterable, Optional

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from visionpf_ros import topics
from visionpf_ros.core.monitoring.health import RateTracker, Status, recorder_status
from visionpf_ros.nodes.diagnostics import NodeDiagnostics, hardware_id, status_name
from visionpf_ros.nodes.parameters import NodeParameters
from visionpf_ros.nodes.runner import run_node
from visionpf_ros.recording import (BagDirectoryError, BagWriteError, full_type_name, policy,
                                    qos_dict)
from visionpf_ros.recording.config import RecorderConfig, open_bag, recorder_parameters
from visionpf_ros.recording.losses import MIDDLEWARE, SEQUENCE_GAP, LossMonitor

_RELIABILITY = {policy.RELIABLE: ReliabilityPolicy.RELIABLE,
                policy.BEST_EFFORT: ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {policy.VOLATILE: DurabilityPolicy.VOLATILE,
               policy.TRANSIENT_LOCAL: DurabilityPolicy.TRANSIENT_LOCAL}
_RESYNC = frozenset({"topics", "all_topics", "exclude_topics"})
LOSS_LOG_PERIOD = 5.0  # [s] wall time between "dropped so far" lines while losses grow


def message_class(type_name: str) -> type:
    """``pkg/msg/Type`` -> the generated Python class (needed for the type support only)."""
    pkg, _, name = full_type_name(type_name).split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _name(policy_value: Any) -> str:
    return str(getattr(policy_value, "name", policy_value)).lower()


def offered_qos(profile: QoSProfile) -> dict[str, Any]:
    """Return a publisher's QoS as plain values, as rosbag2 writes it in offered_qos_profiles."""
    return qos_dict(
        history=_name(profile.history), depth=profile.depth,
        reliability=_name(profile.reliability), durability=_name(profile.durability),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=_name(profile.liveliness),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


class RecorderNode(Node):
    """Records ``topics`` (or every topic with ``all_topics``) into ``bag_dir``."""

    def __init__(self, node_name: str = "recorder", *, count_sequence_gaps: bool = False,
                 **node_kwargs: Any):
        """
        ``count_sequence_gaps`` takes each message's info (sequence numbers, receipt time).

        Only for an executor that passes it (``main()`` does; rclpy 7.1's EventsExecutor raises
        SystemError on such callbacks, so it is off for in-process systems).
        """
        super().__init__(node_name, **node_kwargs)
        self._with_info = bool(count_sequence_gaps)
        self._params = NodeParameters(self, recorder_parameters(self.resolve_topic_name),
                                      self._on_change)
        config = self._params.config
        self._known_types = {self.resolve_topic_name(t): type_name
                             for t, type_name in topics.RECORDED.items()}
        self._subs: dict[str, tuple[Any, policy.Subscribed]] = {}
        self._waiting_logged: set[str] = set()
        self._closed = False
        self._close_lock = threading.Lock()
        self._close_failed = False
        self._monitor = LossMonitor(LOSS_LOG_PERIOD)
        # topic -> samples the middleware reported lost
        self.messages_lost: dict[str, int] = self._monitor.middleware_total
        self._stopped_on_failure = False
        self._was_ready = False

        # one clock stamps every message: keep its log time monotonic across clock jumps
        self.writer = open_bag(config, self._params.values, self.get_name(),
                               on_warning=self._on_writer_warning, monotonic_log_time=True)
        # health: O(1) counters per message, read by the 1 Hz diagnostics timer
        self._messages = RateTracker()
        self._bytes_received = 0
        self._write_errors = 0
        self._lost_reported = 0
        self._diagnostics = NodeDiagnostics(self, self._health)
        # Discovery runs on the wall clock: under use_sim_time no /clock may exist yet.
        self._wall_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self._make_discovery_timer(config)
        self._context_down = False
        self.context.on_shutdown(self._on_context_shutdown)
        self._sync_subscriptions()
        self.get_logger().info(f"recording into {self.writer.mcap_path.resolve()} "
                               f"({config.compression}, chunks of {config.chunk_size} B)")

    # ---- parameters ----------------------------------------------------------------------
    def _make_discovery_timer(self, config: RecorderConfig) -> Any:
        return self.create_timer(config.discovery_period, self._sync_subscriptions,
                                 clock=self._wall_clock)

    def _on_change(self, config: RecorderConfig, changed: frozenset[str]) -> None:
        # qos_depth applies to subscriptions created from now on; the rest is read-only
        self.writer.flush_period = config.flush_period
        self.writer.max_queue_bytes = config.max_queue_mb << 20
        if "discovery_period" in changed:
            self._discovery_timer.cancel()
            self.destroy_timer(self._discovery_timer)
            self._discovery_timer = self._make_discovery_timer(config)
        if changed & _RESYNC:
            self._sync_subscriptions()

    # ---- subscriptions -------------------------------------------------------------------
    def _offered(self, topic: str) -> list[dict[str, Any]]:
        return [offered_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]

    def _sync_subscriptions(self) -> None:
        if self._closed:
            return
        self._check_health()
        if self._stopped_on_failure:
            return
        config = self._params.config
        try:
            graph = dict(self.get_topic_names_and_types())
            wanted = policy.wanted_topics(
                [self.resolve_topic_name(t) for t in config.topics if t], self._known_types,
                graph, config.all_topics,
                {self.resolve_topic_name(t) for t in config.exclude_topics if t})
            offered = {t: self._offered(t) for t, type_name in wanted.items() if type_name}
        except Exception as exc:  # noqa: BLE001 - e.g. during shutdown
            self.get_logger().warning(f"graph query failed: {exc}", throttle_duration_sec=2.0)
            return
        current = {topic: state for topic, (_, state) in self._subs.items()}
        for step in policy.sync_steps(wanted, current, graph, offered):
            if step.action == policy.DROP:
                self.destroy_subscription(self._subs.pop(step.topic)[0])
                self.get_logger().info(f"stopped recording {step.topic}")
            elif step.action == policy.WAIT and step.topic not in self._waiting_logged:
                self._waiting_logged.add(step.topic)
                self.get_logger().info(f"waiting for {step.topic} to appear (type unknown)")
            elif step.action == policy.MIXED_TYPES:
                self.get_logger().warning(f"{step.topic} has types {list(step.graph_types)}; "
                                          f"recording {step.type_name} only",
                                          throttle_duration_sec=10.0)
            elif step.action in (policy.SUBSCRIBE, policy.RESUBSCRIBE):
                if step.topic in self._subs:
                    self.destroy_subscription(self._subs.pop(step.topic)[0])
                self._subscribe(step, config.qos_depth)

    def _subscribe(self, step: policy.Step, depth: int) -> None:
        topic, type_name = step.topic, step.type_name
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=_RELIABILITY[step.reliability],
                         durability=_DURABILITY[step.durability])
        events = SubscriptionEventCallbacks(message_lost=partial(self._on_lost, topic))
        try:
            callback = (partial(self._on_message, topic, type_name) if self._with_info
                        else partial(self._on_message_only, topic, type_name))
            sub = self.create_subscription(message_class(type_name), topic, callback, qos,
                                           raw=True, event_callbacks=events)
        except Exception as exc:  # noqa: BLE001 - a missing message package stops no other
            self.get_logger().error(f"cannot record {topic} ({type_name}): {exc}",
                                    throttle_duration_sec=10.0)
            return
        self._subs[topic] = (sub, policy.Subscribed(type_name, step.reliability))
        self.get_logger().info(f"recording {topic} [{type_name}] "
                               f"({step.reliability}, {step.durability}, depth {depth})")

    def _on_lost(self, topic: str, info: Any) -> None:
        # The middleware dropped samples before they reached us.
        self.writer.count_loss(topic, MIDDLEWARE,
                               self._monitor.middleware_lost(topic, info.total_count))
        self.get_logger().warning(f"{topic}: {info.total_count} messages lost before reaching "
                                  "the recorder (raise qos_depth or reduce load)",
                                  throttle_duration_sec=2.0)

    def _on_message_only(self, topic: str, type_name: str, data: bytes) -> None:
        self._on_message(topic, type_name, data, None)

    def _on_message(self, topic: str, type_name: str, data: bytes, info: Any) -> None:
        if self._closed:
            return
        stamp_ns = self.get_clock().now().nanoseconds
        self._messages.tick(stamp_ns * 1e-9)
        self._bytes_received += len(data)
        missing = self._monitor.arrival(topic, info, time.time_ns())
        try:
            if not self.writer.has_topic(topic):
                self.writer.add_topic(topic, type_name, self._offered(topic))
            self.writer.count_loss(topic, SEQUENCE_GAP, missing)
            self.writer.write(topic, data, stamp_ns)
        except Exception as exc:  # noqa: BLE001 - keep the node alive, say why loudly
            self._write_errors += 1
            self.get_logger().error(f"cannot write {topic}: {exc}", throttle_duration_sec=2.0)

    # ---- health: failures, losses, readiness -----------------------------------------------
    def _on_writer_warning(self, text: str) -> None:
        """One line per new problem of the writer (any thread)."""
        writer = getattr(self, "writer", None)  # None while the bag is being opened
        if writer is not None and writer.failed:
            self._log("error", f"{text} (the recorder will exit with status 1)")
        else:
            self._log("warning", text)

    @property
    def failed(self) -> bool:
        """Tell whether the bag could not be written completely (disk full, I/O error)."""
        return self.writer.failed or self._close_failed

    def losses(self) -> dict[str, dict[str, int]]:
        """Return messages dropped so far: topic -> reason -> count (see recording/losses.py)."""
        return self.writer.losses()

    def unmatched_topics(self, topics_: Optional[Iterable[str]] = None) -> list[str]:
        """List topics (recorded or given) that have no subscription with a publisher yet."""
        if topics_ is None:
            names = [self.resolve_topic_name(t) for t in self._params.config.topics if t]
            names += [t for t in self._subs if t not in names]
        else:
            names = [self.resolve_topic_name(t) for t in topics_]
        out = []
        for name in names:
            sub = self._subs.get(name)
            if sub is None or sub[0].get_publisher_count() == 0:
                out.append(name)
        return out

    def unmatched_publishers(self) -> list[str]:
        """
        List recorded topics where the graph knows more publishers than the subscription matched.

        What a start must wait for so that nothing published is missed.
        """
        return [name for name, (sub, _) in self._subs.items()
                if sub.get_publisher_count() < self.count_publishers(name)]

    @property
    def ready(self) -> bool:
        """Every recorded topic matched a publisher: messages sent from now on are recorded."""
        return not self._closed and not self.failed and not self.unmatched_topics()

    def _check_health(self) -> None:
        """On the discovery timer: stop after a failure, log growing losses, log readiness."""
        if self.writer.failed and not self._stopped_on_failure:
            self._stopped_on_failure = True
            for sub, _ in self._subs.values():  # nothing can be written any more
                self.destroy_subscription(sub)
            self._subs.clear()
            self._log("info", "stopped subscribing: nothing can be written any more; stop "
                      "the recorder (status 1) and free space")
        line = self._monitor.report_due(self.writer.losses(), time.monotonic())
        if line:
            self._log("warning", line)
        if not self._stopped_on_failure:
            ready = not self.unmatched_topics()
            if ready and not self._was_ready and self._subs:
                self._log("info", f"all {len(self._subs)} topics connected")
            self._was_ready = ready

    def _health(self, now: float) -> list[Status]:
        # every drop the writer counts: middleware reports, sequence gaps, failed writes
        lost = sum(sum(reasons.values()) for reasons in self.writer.losses().values())
        lost_new, self._lost_reported = lost - self._lost_reported, lost
        try:
            on_disk = os.path.getsize(self.writer.mcap_path)
        except OSError:
            on_disk = 0
        error = self.writer.error
        return [recorder_status(
            status_name(self, "recording"), self._messages.window(now), self._bytes_received,
            on_disk, len(self._subs), lost, lost_new, self._write_errors, self.writer.backlog,
            "" if error is None else str(error), self._closed, str(self.writer.mcap_path),
            hardware_id(self))]

    # ---- shutdown ------------------------------------------------------------------------
    def close(self) -> None:
        """
        Stop recording and finish the bag (MCAP summary + final metadata.yaml).

        Idempotent; a second caller (the context's shutdown, destroy_node) waits for the first.
        """
        with self._close_lock:
            if self._closed:
                return
            self._closed = True
            self._close_bag()

    def _close_bag(self) -> None:
        try:
            self.writer.close()
        except BagWriteError:  # reported once, by the writer, when it happened
            self._close_failed = True
        except Exception as exc:  # noqa: BLE001
            self._close_failed = True
            self._log("error", f"closing the bag failed: {exc}")
        counts = self.writer.topic_counts()
        silent = sorted(t for t in self._subs if not counts.get(t))
        summary = ", ".join(f"{t}: {n}" for t, n in sorted(counts.items())) or "no messages"
        state = "incomplete (see recover_bag) " if self.failed else ""
        self._log("error" if self.failed else "info",
                  f"closed {state}{self.writer.mcap_path}: {summary}")
        for level, line in self._monitor.close_report(self.writer.losses()):
            self._log(level, line)
        if silent and not self._stopped_on_failure:
            self._log("warning", f"no messages on {silent}")

    def _on_context_shutdown(self) -> None:
        # Runs inside Context.shutdown() with the context's lock held: no context.ok() here.
        self._context_down = True
        self.close()

    def _log(self, level: str, text: str) -> None:
        try:
            if self._context_down or not self.context.ok():  # rosout is gone: stderr instead
                raise RuntimeError("context shut down")
            # one call site per severity: rclpy refuses a call site whose severity changes
            logger = self.get_logger()
            if level == "error":
                logger.error(text)
            elif level == "warning":
                logger.warning(text)
            else:
                logger.info(text)
        except Exception:  # noqa: BLE001 - logging may be gone after shutdown
            sys.stderr.write(f"[recorder] {text}\n")  # one write: threads do not interleave

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """
    Record until Ctrl-C or SIGTERM; 1 if the bag could not be written completely.

    ``run_node`` handles signals as a flag, so a second SIGINT neither interrupts the close
    of the bag nor prints a traceback.
    """
    made: list[RecorderNode] = []

    def make() -> RecorderNode:
        # the standalone executor passes message info, so sequence gaps can be counted
        made.append(RecorderNode(count_sequence_gaps=True))
        return made[-1]

    code = run_node(make, "recorder", args,
                    configuration_errors=(FileExistsError, BagDirectoryError))
    return 1 if code == 0 and made and made[0].failed else code


if __name__ == "__main__":
    sys.exit(main())
