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
Counting what a recording lost before it reached the writer (no rclpy).

DDS numbers every sample a publisher sends (``publication_sequence_number`` in rclpy's message
info, 1, 2, 3, ... per publisher). A subscription that sees 7 after 4 never got 5 and 6: they
were overwritten in its KEEP_LAST history while the executor was busy (executor backlog), or
lost on the way (best effort). ``SequenceGaps`` counts them per topic. The message info carries
no publisher id (rclpy 7.1), so with several publishers on a topic each number is matched to
the stream it continues (the one with the highest last number below it). Messages sent before
the subscription matched are not counted: while fewer streams are known than publishers are
matched, a number that would leave a gap starts the stream of a publisher not seen yet (its
first numbers were sent before it matched) instead of counting that gap as lost.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping, Optional

SEQUENCE_GAP = "sequence_gap"  # loss reason: missing publication sequence numbers
MIDDLEWARE = "middleware"  # loss reason: the middleware's own "message lost" events


class SequenceGaps:
    """Missing publication sequence numbers on one topic."""

    def __init__(self, max_streams: int = 16):
        if max_streams < 1:
            raise ValueError(f"max_streams must be >= 1, got {max_streams!r}")
        self.max_streams = int(max_streams)
        self.missing = 0
        self._last: list[int] = []  # last sequence number of each publisher stream
        self._used: list[int] = []  # when each stream was last continued (eviction order)
        self._tick = 0

    @property
    def streams(self) -> int:
        """Count the publisher streams seen (0: no numbered message yet)."""
        return len(self._last)

    def observe(self, sequence: Optional[int],
                publishers: Optional[Callable[[], int]] = None) -> int:
        """
        Account one received message; returns how many went missing right before it.

        ``publishers()``: how many publishers the subscription has matched (asked only when a
        gap would be counted).
        """
        if sequence is None or sequence <= 0:  # the middleware does not number samples
            return 0
        self._tick += 1
        best = -1
        for i, last in enumerate(self._last):
            if last < sequence and (best < 0 or last > self._last[best]):
                best = i
        if best >= 0 and sequence - self._last[best] > 1 and publishers is not None \
                and len(self._last) < publishers():
            best = -1  # the first number seen of a publisher that has no stream yet
        if best < 0:  # a new publisher (or one that restarted): nothing known before it
            if len(self._last) >= self.max_streams:
                oldest = self._used.index(min(self._used))
                del self._last[oldest], self._used[oldest]
            self._last.append(sequence)
            self._used.append(self._tick)
            return 0
        gap = sequence - self._last[best] - 1
        self._last[best] = sequence
        self._used[best] = self._tick
        self.missing += gap
        return gap


def format_losses(losses: Mapping[str, Mapping[str, int]]) -> str:
    """Format losses as ``/a: 12 (queue_full 2, sequence_gap 10); /b: 3 (...)``, or ``none``."""
    parts = []
    for topic in sorted(losses):
        reasons = {r: n for r, n in losses[topic].items() if n}
        if reasons:
            detail = ", ".join(f"{r} {n}" for r, n in sorted(reasons.items()))
            parts.append(f"{topic}: {sum(reasons.values())} ({detail})")
    return "; ".join(parts) or "none"


class LossMonitor:
    """
    What a recorder node tracks about arrivals and losses, and when it says so (no ROS).

    ``arrival`` takes rclpy's message info (a dict, or None when the executor gives none):
    sequence gaps per topic and the longest wait from DDS receipt to the callback.
    """

    def __init__(self, log_period: float = 5.0):
        self.log_period = float(log_period)
        self.max_delay_s: dict[str, float] = {}  # topic -> longest receipt-to-callback time
        self.middleware_total: dict[str, int] = {}  # topic -> the middleware's lost count
        self._gaps: dict[str, SequenceGaps] = {}
        self._logged: dict[str, dict[str, int]] = {}
        self._logged_at = -float("inf")

    def arrival(self, topic: str, info: Optional[Mapping[str, Any]], now_ns: int,
                publishers: Optional[Callable[[], int]] = None) -> int:
        """
        Account one message; returns how many of ``topic`` went missing right before it.

        ``publishers``: see :meth:`SequenceGaps.observe`.
        """
        gaps = self._gaps.setdefault(topic, SequenceGaps())  # kept across re-subscriptions
        if not info:
            return 0
        received = info.get("received_timestamp") or 0
        if received > 0:  # the executor's backlog, in wall time
            delay = (now_ns - received) / 1e9
            if delay > self.max_delay_s.get(topic, 0.0):
                self.max_delay_s[topic] = delay
        return gaps.observe(info.get("publication_sequence_number"), publishers)

    def middleware_lost(self, topic: str, total: int) -> int:
        """
        Return the middleware's new "lost" count for ``topic``.

        To be counted as a loss only where no sequence numbers are seen (elsewhere the gaps
        count the same samples).
        """
        new = max(0, int(total) - self.middleware_total.get(topic, 0))
        self.middleware_total[topic] = max(int(total), self.middleware_total.get(topic, 0))
        gaps = self._gaps.get(topic)
        return 0 if gaps is not None and gaps.streams else new

    def report_due(self, losses: Mapping[str, Mapping[str, int]], now: float) -> str:
        """
        Return the 'dropped so far: ...' line when due, else ''.

        Due when a topic starts losing, or every log_period while losses grow.
        """
        if losses == self._logged:
            return ""
        new_topic = any(t not in self._logged for t in losses)
        if not new_topic and now - self._logged_at < self.log_period:
            return ""
        self._logged = {t: dict(r) for t, r in losses.items()}
        self._logged_at = now
        return f"dropped so far: {format_losses(losses)}"

    def close_report(self, losses: Mapping[str, Mapping[str, int]]) -> list[tuple[str, str]]:
        """(level, line) for the close summary: the losses and slow deliveries."""
        lines = [("warning", f"dropped before reaching the bag: {format_losses(losses)}")
                 if losses else ("info", "no message dropped")]
        slow = {t: round(d, 3) for t, d in sorted(self.max_delay_s.items()) if d >= 0.1}
        if slow:
            lines.append(("info", f"longest wait before the recorder took a message [s]: {slow}"))
        if self.middleware_total:
            lines.append(("warning", f"middleware reported lost messages: "
                                     f"{dict(sorted(self.middleware_total.items()))}"))
        return lines
