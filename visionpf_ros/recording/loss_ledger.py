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
The loss ledger: every message a bag does not hold, per topic and reason (no rclpy).

The writer adds its own drops (``QUEUE_FULL``, ``WRITE_FAILED``, ``CONVERSION_FAILED``); the
recorder adds what never reached the writer (``losses.SEQUENCE_GAP``, ``losses.MIDDLEWARE``).
The ledger is what ``BagWriter.losses()``, ``metadata.yaml`` and the MCAP
``visionpf_ros.losses`` record report.
"""
from __future__ import annotations

import threading
from typing import Callable

QUEUE_FULL = "queue_full"  # the queue to the writer thread was full
WRITE_FAILED = "write_failed"  # the disk failed: in the open chunk, queued, or sent after
CONVERSION_FAILED = "conversion_failed"  # e.g. an image the recorder could not compress


class LossLedger:
    """Topic -> reason -> count of lost messages; thread safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._losses: dict[str, dict[str, int]] = {}

    def add(self, topic: str, reason: str, count: int = 1) -> None:
        """Count ``count`` messages of ``topic`` lost for ``reason`` (nothing for count <= 0)."""
        if count <= 0:
            return
        with self._lock:
            per_topic = self._losses.setdefault(topic, {})
            per_topic[reason] = per_topic.get(reason, 0) + int(count)

    def snapshot(self) -> dict[str, dict[str, int]]:
        """Return a copy: topic -> reason -> count."""
        with self._lock:
            return {t: dict(r) for t, r in self._losses.items()}


class WarnOnce:
    """Hand one line per new problem to ``on_warning`` (any thread); a broken logger is ignored."""

    def __init__(self, on_warning: Callable[[str], None] | None):
        self._on_warning = on_warning
        self._lock = threading.Lock()
        self._seen: set[tuple[str, str]] = set()

    def __call__(self, key: tuple[str, str], text: str) -> None:
        """Say ``text`` unless ``key`` was said before."""
        with self._lock:
            if key in self._seen:
                return
            self._seen.add(key)
        if self._on_warning is not None:
            try:
                self._on_warning(text)
            except Exception:  # noqa: BLE001 - a broken logger must not stop the writer
                pass
