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
What the recorder node decides between its ROS calls (no rclpy).

``RecorderSession`` opens the ``BagWriter``, takes each message (with rclpy's message info)
to it, accounts what was lost on the way (``losses.LossMonitor``), and on the discovery tick
says when to stop subscribing (the disk failed), when losses grew, when every topic connected;
it builds the diagnostics status and the summary at close. What it says goes to
``log(level, line)`` (the node's logger, see ``log_line``).
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, Collection, Mapping, Optional

from visionpf_ros.core.monitoring.health import RateTracker, Status, recorder_status

from . import image_compression, policy
from .bag_writer import BagWriter, BagWriteError
from .losses import MIDDLEWARE, SEQUENCE_GAP, LossMonitor

LOSS_LOG_PERIOD = 5.0  # [s] wall time between "dropped so far" lines while losses grow
CONNECTED_SETTLE_S = 2.0  # [s] a "connected" with topics nobody publishes must hold this long
Log = Callable[[str, str], None]  # (level: "info" | "warning" | "error", text)


class RecorderSession:
    """One recording: the writer, what it lost, and what the node must say about it."""

    def __init__(self, open_writer: Callable[[Callable[[str], None]], BagWriter], log: Log,
                 config: Any = None, loss_log_period: float = LOSS_LOG_PERIOD):
        """
        ``open_writer(on_warning)`` opens the bag; ``log`` gets every line to say.

        ``config`` (a ``RecorderConfig``; None: its defaults) says how images are stored.
        """
        self.log = log
        self.image_format = getattr(config, "image_format", "png")
        self.jpeg_quality = getattr(config, "jpeg_quality", image_compression.JPEG_QUALITY)
        self._bag_topics: dict[str, str] = {}  # subscribed topic -> its topic in the bag
        self.monitor = LossMonitor(loss_log_period)
        self.stopped_on_failure = False  # the subscriptions were dropped: nothing can be written
        self.close_failed = False
        self.write_errors = 0
        self._messages = RateTracker()  # O(1) per message, read by the 1 Hz diagnostics
        self._bytes_received = 0
        self._lost_reported = 0
        # "connected" said for: the listed topics nothing publishes (None: not connected)
        self._connected: tuple[str, ...] | None = None
        self._state: tuple[str, ...] | None = None
        self._state_since = 0.0
        self._waiting_logged: set[str] = set()  # topics whose WAIT was said
        self._logged_at: dict[str, float] = {}  # level -> last throttled line (monotonic)
        self.writer: BagWriter | None = None  # None while the bag is being opened
        self.writer = open_writer(self._writer_warning)

    @property
    def failed(self) -> bool:
        """Tell whether the bag could not be written completely (disk full, I/O error)."""
        return self.writer.failed or self.close_failed

    def message(self, topic: str, type_name: str, data: bytes, info: Optional[Mapping[str, Any]],
                stamp_ns: int, offered: Callable[[str], list[dict[str, Any]]],
                publishers: Optional[Callable[[], int]] = None) -> None:
        """
        Account and queue one message; say (at most every 2 s) why it cannot be written.

        ``publishers()``: the publishers the topic's subscription matched (see ``losses``).
        """
        self._messages.tick(stamp_ns * 1e-9)
        self._bytes_received += len(data)
        missing = self.monitor.arrival(topic, info, time.time_ns(), publishers)
        bag_topic = self._bag_topics.get(topic, topic)
        try:
            if topic not in self._bag_topics:
                bag_topic, bag_type = image_compression.recorded_as(topic, type_name,
                                                                    self.image_format)
                self.writer.add_topic(bag_topic, bag_type, offered(topic),
                                      image_compression.converter(
                                          type_name, self.image_format, self.jpeg_quality))
                self._bag_topics[topic] = bag_topic
            self.writer.count_loss(bag_topic, SEQUENCE_GAP, missing)
            self.writer.write(bag_topic, data, stamp_ns)
        except Exception as exc:  # noqa: BLE001 - keep the node alive, say why loudly
            self.write_errors += 1
            self._log_throttled("error", f"cannot write {bag_topic}: {exc}", "write")

    def bag_topic(self, topic: str, type_name: str = "") -> str:
        """Return the bag's name for a subscribed topic (``T/compressed`` for a raw image)."""
        if topic in self._bag_topics or not type_name:
            return self._bag_topics.get(topic, topic)
        return image_compression.recorded_as(topic, type_name, self.image_format)[0]

    def middleware_lost(self, topic: str, total: int) -> None:
        """Account the middleware's "message lost" event; warn at most every 2 s."""
        self.writer.count_loss(self.bag_topic(topic), MIDDLEWARE,
                               self.monitor.middleware_lost(topic, total))
        self._log_throttled("warning", f"{topic}: {total} messages lost before reaching the "
                                       "recorder (raise qos_depth or reduce load)", "lost")

    def _log_throttled(self, level: str, text: str, key: str, period: float = 2.0) -> None:
        now = time.monotonic()
        if now - self._logged_at.get(key, -float("inf")) >= period:
            self._logged_at[key] = now
            self.log(level, text)

    def apply(self, config: Any) -> None:
        """Take a changed ``RecorderConfig``'s run-time writer settings."""
        self.writer.flush_period = config.flush_period
        self.writer.max_queue_bytes = config.max_queue_mb << 20

    def sync(self, steps: list[policy.Step], subscribed: Collection[str],
             subscribe: Callable[[policy.Step], None],
             unsubscribe: Callable[[str], None]) -> None:
        """Carry out ``policy.sync_steps`` through the node's ``subscribe``/``unsubscribe``."""
        for step in steps:
            if step.action in policy.REPLACING and step.topic in subscribed:
                unsubscribe(step.topic)
            if step.action in (policy.SUBSCRIBE, policy.RESUBSCRIBE):
                subscribe(step)
            elif step.action == policy.MIXED_TYPES:
                self._log_throttled("warning", policy.describe(step), f"mixed {step.topic}", 10.0)
            elif step.action == policy.DROP:
                self.log("info", policy.describe(step))
            elif step.topic not in self._waiting_logged:  # WAIT: said once per topic
                self._waiting_logged.add(step.topic)
                self.log("info", policy.describe(step))

    def _writer_warning(self, text: str) -> None:  # any thread
        if self.writer is not None and self.writer.failed:
            self.log("error", f"{text} (the recorder will exit with status 1)")
        else:
            self.log("warning", text)

    def tick(self, unmatched: list[str], subscribed: Collection[str],
             publishers: Callable[[str], int] = lambda topic: 1) -> None:
        """
        On the discovery timer: log what changed; sets ``stopped_on_failure`` after a failure.

        ``unmatched``: the recorded topics without a matched publisher; ``publishers(topic)``:
        how many the graph has. A listed topic that nothing publishes (a debug image switched
        off, say) does not keep "connected" from being said: the line names it, once that
        state has held ``CONNECTED_SETTLE_S`` (the nodes of a launch come up one by one).
        """
        if self.writer.failed and not self.stopped_on_failure:
            self.stopped_on_failure = True
            self.log("info", "stopped subscribing: nothing can be written any more; stop the "
                             "recorder (status 1) and free space")
        line = self.monitor.report_due(self.writer.losses(), time.monotonic())
        if line:
            self.log("warning", line)
        if self.stopped_on_failure:
            return
        waiting = tuple(t for t in unmatched if not publishers(t))
        state = waiting if subscribed and len(waiting) == len(unmatched) else None
        now = time.monotonic()
        if state != self._state:  # nodes come up one by one: say a state that holds
            self._state, self._state_since = state, now
        held = now - self._state_since >= CONNECTED_SETTLE_S or not state
        if state is not None and held and state != self._connected:
            connected = sum(1 for t in subscribed if t not in unmatched)
            self.log("info", f"all {connected} topics connected" if not state else
                     f"all {connected} published topics connected (nothing publishes "
                     f"{', '.join(state)} yet)")
            self._connected = state
        elif state is None:
            self._connected = None

    def status(self, now: float, name: str, subscribed: int, closed: bool,
               hardware_id: str) -> Status:
        """Diagnostics: rate, bytes, every drop the writer counts (new ones warn)."""
        lost = sum(sum(reasons.values()) for reasons in self.writer.losses().values())
        lost_new, self._lost_reported = lost - self._lost_reported, lost
        try:
            on_disk = os.path.getsize(self.writer.mcap_path)
        except OSError:
            on_disk = 0
        error = self.writer.error
        return recorder_status(
            name, self._messages.window(now), self._bytes_received, on_disk, subscribed, lost,
            lost_new, self.write_errors, self.writer.backlog, "" if error is None else str(error),
            closed, str(self.writer.mcap_path), hardware_id)

    def close(self, subscribed: list[str]) -> None:
        """Finish the bag; log the summary: counts, losses, topics that stayed silent."""
        lines: list[tuple[str, str]] = []
        try:
            self.writer.close()
        except BagWriteError:  # reported once, by the writer, when it happened
            self.close_failed = True
        except Exception as exc:  # noqa: BLE001
            self.close_failed = True
            lines.append(("error", f"closing the bag failed: {exc}"))
        counts = self.writer.topic_counts()
        summary = ", ".join(f"{t}: {n}" for t, n in sorted(counts.items())) or "no messages"
        state = "incomplete (see recover_bag) " if self.failed else ""
        lines.append(("error" if self.failed else "info",
                      f"closed {state}{self.writer.mcap_path}: {summary}"))
        lines += self.monitor.close_report(self.writer.losses())
        silent = sorted(t for t in subscribed if not counts.get(self.bag_topic(t)))
        if silent and not self.stopped_on_failure:
            lines.append(("info", f"no messages on {silent} (their publishers sent none)"))
        for level, line in lines:
            self.log(level, line)


def log_line(logger: Any, level: str, text: str) -> None:
    """Log ``text`` at ``level`` on an rclpy logger, or on stderr when it is None or gone."""
    try:
        if logger is None:
            raise RuntimeError("no logger")
        # one call site per severity: rclpy refuses a call site whose severity changes
        if level == "error":
            logger.error(text)
        elif level == "warning":
            logger.warning(text)
        else:
            logger.info(text)
    except Exception:  # noqa: BLE001 - logging may be gone after shutdown
        sys.stderr.write(f"[recorder] {text}\n")  # one write: threads do not interleave
