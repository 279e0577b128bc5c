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
The writer thread: a queue bounded in bytes, and the one thread that writes the bag (no rclpy).

Callers (subscription callbacks) ``offer`` serialized messages to ``WriteQueue`` and never block
on compression or disk: what does not fit is refused (the caller counts it). ``WriterThread``
takes the items off the queue in order, a batch at a time (every ``BATCH_PERIOD``, at once for
control items), and drives the layers below: ``McapStorage`` (the file),
``MetadataFile`` (metadata.yaml), ``LossLedger`` and ``DiskReserve``. It cuts the open chunk
when its first record is ``flush_period`` old. When a write fails it stops writing, keeps what
is on disk readable, counts every later message as ``write_failed`` and keeps releasing the
barriers, so ``flush()`` and ``close()`` return at once.
"""
from __future__ import annotations

import collections
import contextlib
import errno
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

from .bag_metadata import TopicInfo
from .disk_reserve import DiskReserve
from .loss_ledger import CONVERSION_FAILED, WRITE_FAILED, LossLedger
from .metadata_file import MetadataFile
from .storage import McapStorage

DEFAULT_MAX_QUEUE_BYTES = 128 << 20  # ~2.5 s of camera images at the zstd writer's rate
MESSAGE_OVERHEAD = 64  # bytes counted per queued message on top of its payload
BATCH_PERIOD = 0.05  # [s] longest the writer thread sleeps while messages are queued
WAKE_FRACTION = 0.25  # a queue this full wakes the writer at once


def describe_os_error(exc: BaseException) -> str:
    """Return a short reason: 'disk full (No space left on device)', 'Permission denied', ..."""
    if isinstance(exc, OSError):
        reason = exc.strerror or str(exc)
        if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
            return f"disk full ({reason})"
        return reason
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


@dataclass
class QueuedMessage:
    """One serialized message on its way to the file."""

    topic: str
    data: bytes
    log_time: int
    publish_time: int

    @property
    def size(self) -> int:
        """Bytes it counts against the queue's bound."""
        return len(self.data) + MESSAGE_OVERHEAD


@dataclass
class AddTopic:
    """Register a topic's schema and channel; ``convert`` makes each message the stored one."""

    info: TopicInfo
    convert: Callable[[bytes], bytes] | None = None


@dataclass
class AddMetadata:
    """Write an MCAP Metadata record."""

    name: str
    data: dict[str, str]


@dataclass
class Barrier:
    """Set ``done`` once everything before is written (and the bag finished, with ``close``)."""

    done: threading.Event
    close: bool = False


class WriteQueue:
    """
    FIFO from the callers to the writer thread; messages bounded to ``max_bytes`` in total.

    The writer takes what is queued in batches: a message does not wake it (a wake-up per
    message made the callers' thread wait for the GIL while the writer ran), it looks every
    ``BATCH_PERIOD`` or as soon as a control item comes or the queue is ``WAKE_FRACTION`` full.
    """

    def __init__(self, max_bytes: int = DEFAULT_MAX_QUEUE_BYTES):
        self.max_bytes = int(max_bytes)
        self._items: collections.deque[Any] = collections.deque()  # append/popleft: atomic
        self._wake = threading.Event()
        self._enqueued = self._dequeued = 0
        self._bytes_in = 0  # caller side only (the caller serialises its offers)
        self._bytes_out = 0  # writer thread only: queued bytes = in - out, no lock needed

    @property
    def backlog(self) -> int:
        """Messages queued but not yet taken."""
        return self._enqueued - self._dequeued

    @property
    def queued_bytes(self) -> int:
        """Bytes waiting (bounded by ``max_bytes``)."""
        return self._bytes_in - self._bytes_out

    def offer(self, topic: str, data: bytes, log_time: int, publish_time: int) -> bool:
        """Queue a message if it fits; False (not queued) otherwise. Callers hold one lock."""
        size = len(data) + MESSAGE_OVERHEAD
        queued = self.queued_bytes + size
        if queued > self.max_bytes:
            return False
        self._bytes_in += size
        self._enqueued += 1
        self._items.append(QueuedMessage(topic, bytes(data), log_time, publish_time))
        if queued > self.max_bytes * WAKE_FRACTION:
            self._wake.set()  # drain before the bound refuses messages
        return True

    def put(self, item: AddTopic | AddMetadata | Barrier) -> None:
        """Queue a control item (never refused) and wake the writer."""
        self._items.append(item)
        self._wake.set()

    def take(self, timeout: float | None) -> collections.deque[Any]:
        """
        Wait, then return every item queued, in order (writer thread; may be empty).

        Waits ``BATCH_PERIOD`` (or ``timeout`` if shorter), less when woken.
        """
        self._wake.wait(BATCH_PERIOD if timeout is None else min(timeout, BATCH_PERIOD))
        self._wake.clear()  # before draining: an item put after this wakes the next take
        batch: collections.deque[Any] = collections.deque()
        items = self._items
        while items:
            item = items.popleft()
            if isinstance(item, QueuedMessage):
                self._dequeued += 1
                self._bytes_out += item.size
            batch.append(item)
        return batch


class WriterThread:
    """Serve a ``WriteQueue`` into the storage until a closing ``Barrier``."""

    def __init__(self, name: str, items: WriteQueue, storage: McapStorage,
                 metadata: MetadataFile, ledger: LossLedger, reserve: DiskReserve,
                 warn: Callable[[tuple[str, str], str], None], flush_period: float):
        self.items = items
        self.storage = storage
        self.metadata = metadata
        self.flush_period = float(flush_period)  # [s] longest a record waits in the open chunk
        self.error: BaseException | None = None  # set once, when writing failed
        self._ledger = ledger
        self._reserve = reserve
        self._warn = warn
        self._closing: Barrier | None = None  # the close being served
        self._converters: dict[str, Callable[[bytes], bytes]] = {}  # topic -> its conversion
        self._pending: collections.deque[Any] = collections.deque()  # taken, not yet handled
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> None:
        """Start serving."""
        self._thread.start()

    def join(self, timeout: float | None) -> None:
        """Wait for the thread to end."""
        self._thread.join(timeout)

    def wait(self, done: threading.Event, timeout: float | None) -> bool:
        """Wait for a barrier; returns early (False) if the thread is gone."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not done.is_set():
            if not self._thread.is_alive():
                return done.is_set()
            if deadline is not None and time.monotonic() >= deadline:
                return False
            done.wait(0.05)
        return True

    def _run(self) -> None:
        try:
            self._serve()
        except BaseException as exc:  # noqa: BLE001 - reported through .error and close()
            self._fail(exc)
            if self._closing is not None:  # failed while finishing: nothing more will come
                with contextlib.suppress(OSError):
                    self.storage.close()
                self._closing.done.set()
                return
            self._drain_after_failure()

    def _serve(self) -> None:
        storage = self.storage
        pending = self._pending
        while True:
            timeout = None
            if storage.open_since is not None:
                timeout = max(0.0, storage.open_since + self.flush_period - time.monotonic())
            pending.extend(self.items.take(timeout))
            while pending:
                item = pending.popleft()  # a failure here: _fail counts it, the drain the rest
                if isinstance(item, QueuedMessage):
                    data = self._converted(item)
                    if data is not None and storage.write(item.topic, data, item.log_time,
                                                          item.publish_time):
                        self.metadata.write_if_due(storage.durable)
                elif isinstance(item, AddTopic):
                    if item.convert is not None:
                        self._converters[item.info.name] = item.convert
                    storage.register(item.info)
                    self.metadata.add_topic(item.info)
                elif isinstance(item, AddMetadata):
                    storage.add_metadata(item.name, item.data)
                elif isinstance(item, Barrier):
                    if item.close:
                        self._closing = item
                        self._finish()
                        item.done.set()
                        return
                    self._cut_chunk(force_metadata=True)
                    item.done.set()
                if (storage.open_since is not None
                        and time.monotonic() >= storage.open_since + self.flush_period):
                    self._cut_chunk()
            if (storage.open_since is not None
                    and time.monotonic() >= storage.open_since + self.flush_period):
                self._cut_chunk()

    def _converted(self, item: QueuedMessage) -> bytes | None:
        """Return the bytes to store (converted here, off the callbacks); None: counted lost."""
        convert = self._converters.get(item.topic)
        if convert is None:
            return item.data
        try:
            return convert(item.data)
        except ValueError as exc:  # a malformed message: drop it, count it, say so once
            self._ledger.add(item.topic, CONVERSION_FAILED, 1)
            self._warn((item.topic, CONVERSION_FAILED),
                       f"{item.topic}: a message could not be converted ({exc}); such messages "
                       "are dropped and counted")
            return None

    def _cut_chunk(self, force_metadata: bool = False) -> None:
        self.storage.cut_chunk()
        if force_metadata:
            self.metadata.write(self.storage.durable)
        else:
            self.metadata.write_if_due(self.storage.durable)

    def _fail(self, exc: BaseException) -> None:
        """Stop writing: keep what is on disk readable and say so once."""
        self.error = exc  # from now on callers drop their messages as write_failed
        kept = "the file keeps every complete chunk"
        self._reserve.release()  # room for the metadata.yaml below
        # The open chunk never reached the disk complete: those messages are lost.
        for topic, n in self.storage.forget_open_chunk().items():
            self._ledger.add(topic, WRITE_FAILED, n)
        try:
            self.storage.cut_back()
            kept = "the file was cut back to its last complete chunk"
            self.metadata.write(self.storage.durable)
        except Exception:  # noqa: BLE001 - the disk may still refuse; what is there reads back
            pass
        n = sum(self.storage.durable.counts.values())
        self._warn(("writer", "failed"),
                   f"writing {self.storage.path} failed: {describe_os_error(exc)}. Recording "
                   f"stopped with {n} messages readable ({kept}); later messages are "
                   "dropped and counted")

    def _drain_after_failure(self) -> None:
        """Serve the queue without writing: count the drops, release every barrier."""
        pending = self._pending
        while True:
            if not pending:
                pending.extend(self.items.take(None))
                continue
            item = pending.popleft()
            if isinstance(item, QueuedMessage):
                self._ledger.add(item.topic, WRITE_FAILED, 1)
            elif isinstance(item, AddTopic):
                self.metadata.add_topic(item.info)
            elif isinstance(item, Barrier):
                if item.close:
                    with contextlib.suppress(Exception):
                        self.metadata.write(self.storage.durable)  # the final drop counts
                    with contextlib.suppress(OSError):
                        self.storage.close()
                    item.done.set()
                    return
                item.done.set()

    def _finish(self) -> None:
        # Every message into a complete chunk, then the final metadata.yaml, then the footer:
        # a kill at any point leaves a metadata.yaml that the file's messages agree with.
        storage = self.storage
        storage.cut_chunk()
        storage.sync()
        self._reserve.release()  # the space for the last metadata.yaml and the summary
        meta = self.metadata.write(storage.written, fsync=storage.fsync)
        for name, data in self.metadata.closing_records(meta):
            storage.add_metadata(name, data)
        storage.finish()
