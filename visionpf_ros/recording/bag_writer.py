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
rosbag2-style MCAP bag writer (no rclpy): ``<bag_dir>/<bag_name>_0.mcap`` + ``metadata.yaml``.

``BagWriter`` is the caller's side; it composes one small class per layer, as rosbag2 does:

- ``writer_thread``: ``WriteQueue`` (bounded in bytes: back-pressure by dropping, never by
  blocking the caller) and ``WriterThread`` (the one thread that writes, cuts chunks after
  ``flush_period``, handles a failed disk);
- ``storage.McapStorage``: the MCAP file, chunked by the ``mcap`` library, each chunk straight
  to the kernel;
- ``metadata_file.MetadataFile``: metadata.yaml, rewritten atomically as chunks land;
- ``loss_ledger.LossLedger``: every message the bag does not hold, per topic and reason;
- ``disk_reserve.DiskReserve``: space held back for the final metadata.yaml on a full disk.

Failures: a bag folder that cannot be written raises ``BagDirectoryError`` at once. An error
while writing (a full disk) is reported once through ``on_warning``; the file is cut back to its
last complete chunk (everything before stays readable), later messages are dropped and counted,
and ``close()`` returns at once and raises ``BagWriteError``. A SIGKILL loses at most the open
chunk and what is still queued; ``bag_reader.recover_bag`` rebuilds file and metadata.yaml.
With ``monotonic_log_time`` (the recorder's choice: its log times come from one clock) log
times never go backwards (``timeline.MonotonicLogTime``; the clock reading is kept as
``publish_time``).
"""
from __future__ import annotations

import atexit
import errno
import os
import threading
import time
import weakref
from pathlib import Path
from typing import Any, Callable, Mapping

from . import bag_metadata
from .bag_metadata import RUN_METADATA_NAME, TopicInfo
from .disk_reserve import DiskReserve
from .loss_ledger import QUEUE_FULL, WRITE_FAILED, LossLedger, WarnOnce
from .metadata_file import MetadataFile
from .msgdefs import full_type_name, message_definition, type_hash
from .storage import COMPRESSIONS, MIN_CHUNK_SIZE, McapStorage, mcap_file_name
from .timeline import ClockJump, MonotonicLogTime
from .writer_thread import (DEFAULT_MAX_QUEUE_BYTES, AddMetadata, AddTopic, Barrier, WriteQueue,
                            WriterThread, describe_os_error)


class BagDirectoryError(OSError):
    """The bag folder cannot be created or written (read-only, under a regular file, full)."""

    def __init__(self, code: int | None, message: str):
        super().__init__(message)  # str() is the message alone: it is the one-line error
        self.errno = code


class BagWriteError(RuntimeError):
    """Writing the bag failed while recording (e.g. the disk filled up)."""


_OPEN_WRITERS: "weakref.WeakSet[BagWriter]" = weakref.WeakSet()


@atexit.register
def _close_open_writers() -> None:  # a forgotten close() still ends with a complete file
    for writer in list(_OPEN_WRITERS):
        try:
            writer.close()
        except Exception:  # noqa: BLE001
            pass


class BagWriter:
    """
    Write serialized messages into a rosbag2 MCAP bag directory.

    Thread safe: ``add_topic``/``write``/``add_metadata``/``count_loss`` may be called from any
    thread. ``on_warning(text)`` (any thread) gets one line per new problem: the writer failing,
    a topic starting to lose messages to a full queue, a clock jump.
    """

    def __init__(self, bag_dir: str | os.PathLike[str], *, compression: str = "zstd",
                 chunk_size: int = 1 << 20, flush_period: float = 1.0,
                 metadata_period: float = 0.5, overwrite: bool = False,
                 metadata: Mapping[str, str] | None = None, fsync: bool = False,
                 max_queue_bytes: int = DEFAULT_MAX_QUEUE_BYTES, monotonic_log_time: bool = False,
                 on_warning: Callable[[str], None] | None = None):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {sorted(COMPRESSIONS)}, "
                             f"got {compression!r}")
        if int(chunk_size) < MIN_CHUNK_SIZE:
            raise ValueError(f"chunk_size must be >= {MIN_CHUNK_SIZE} bytes, got {chunk_size!r}")
        if not flush_period > 0.0:
            raise ValueError(f"flush_period must be > 0 s, got {flush_period!r}")
        if int(max_queue_bytes) < 1:
            raise ValueError(f"max_queue_bytes must be >= 1, got {max_queue_bytes!r}")
        self.bag_dir = self.path = Path(bag_dir)
        self.file_name = mcap_file_name(self.bag_dir)
        self.mcap_path = self.bag_dir / self.file_name
        self.compression = compression
        self.chunk_size = int(chunk_size)  # fixed for the file (the library's chunking)
        self._lock = threading.Lock()  # caller side: the queue's offers, the timeline, closing
        self._closed = False
        self._close_request: Barrier | None = None
        self._topics_added: set[str] = set()
        self._received = 0
        self._timeline = MonotonicLogTime() if monotonic_log_time else None
        self._warn_once = WarnOnce(on_warning)
        self._ledger = LossLedger()
        self._queue = WriteQueue(max_queue_bytes)
        self._reserve = DiskReserve(self.bag_dir)
        self._metadata = MetadataFile(self.bag_dir, self.file_name, metadata_period,
                                      self._ledger, lambda: self.clock_jumps)
        self.custom_data: dict[str, str] = self._metadata.custom_data  # more metadata.yaml data
        storage = self._open(overwrite, metadata, fsync)
        self._thread = WriterThread(f"bag_writer:{self.file_name}", self._queue, storage,
                                    self._metadata, self._ledger, self._reserve,
                                    self._warn_once, flush_period)
        self._storage = storage
        self._thread.start()
        _OPEN_WRITERS.add(self)

    def _open(self, overwrite: bool, metadata: Mapping[str, str] | None,
              fsync: bool) -> McapStorage:
        """Create the folder, the reserve and the MCAP header; OS errors: BagDirectoryError."""
        where = self.bag_dir
        try:
            if where.exists() or where.is_symlink():
                if not where.is_dir():
                    raise NotADirectoryError(errno.ENOTDIR, "exists and is not a directory")
                existing = [p for p in where.iterdir()
                            if p.suffix == ".mcap" or p.name == bag_metadata.METADATA_FILE
                            or ".mcap.truncated" in p.name]  # recover_bag's backups
                self._reserve.release()  # left by a killed writer
                if existing and not overwrite:
                    raise FileExistsError(
                        f"bag directory {where} already holds a bag ({existing[0].name}); "
                        "choose another bag_dir or overwrite")
                for p in existing:
                    p.unlink()
            where.mkdir(parents=True, exist_ok=True)
            self._reserve.take()
            header = None
            if metadata:
                header = (RUN_METADATA_NAME, {str(k): str(v) for k, v in metadata.items()})
            storage = McapStorage(self.mcap_path, compression=self.compression,
                                  chunk_size=self.chunk_size, fsync=fsync,
                                  header_metadata=header)
            self._metadata.write(storage.durable)
            return storage
        except FileExistsError as exc:
            if exc.errno is None:  # our own "already holds a bag"
                raise
            raise BagDirectoryError(exc.errno, f"cannot record into {where}: "
                                    f"{describe_os_error(exc)}") from exc
        except OSError as exc:
            raise BagDirectoryError(exc.errno, f"cannot record into {where}: "
                                    f"{describe_os_error(exc)}") from exc

    # ---- state -------------------------------------------------------------------------
    @property
    def flush_period(self) -> float:
        """Longest wall time [s] a message waits in the open chunk; settable while recording."""
        return self._thread.flush_period

    @flush_period.setter
    def flush_period(self, value: float) -> None:
        if not value > 0.0:
            raise ValueError(f"flush_period must be > 0 s, got {value!r}")
        self._thread.flush_period = float(value)

    @property
    def max_queue_bytes(self) -> int:
        """Bound of the queue to the writer thread [B]; settable while recording."""
        return self._queue.max_bytes

    @max_queue_bytes.setter
    def max_queue_bytes(self, value: int) -> None:
        if int(value) < 1:
            raise ValueError(f"max_queue_bytes must be >= 1, got {value!r}")
        self._queue.max_bytes = int(value)

    @property
    def error(self) -> BaseException | None:
        """Why writing failed, None while it works."""
        return self._thread.error

    @property
    def failed(self) -> bool:
        """Tell whether writing has failed, see ``error``; messages are dropped from then on."""
        return self.error is not None

    @property
    def messages_received(self) -> int:
        """Messages given to ``write()`` (written, queued or dropped)."""
        return self._received

    @property
    def messages_written(self) -> int:
        """Messages handed to the MCAP writer (in a finished chunk or the open one)."""
        return self._storage.messages_written

    @property
    def backlog(self) -> int:
        """Messages queued but not yet written."""
        return self._queue.backlog

    @property
    def queued_bytes(self) -> int:
        """Bytes waiting in the queue (bounded by ``max_queue_bytes``)."""
        return self._queue.queued_bytes

    @property
    def closed(self) -> bool:
        """Whether close() was called."""
        return self._closed

    @property
    def clock_jumps(self) -> list[ClockJump]:
        """Backward jumps of the log-time clock seen so far (absorbed, see timeline.py)."""
        with self._lock:
            return list(self._timeline.jumps) if self._timeline else []

    def topic_counts(self) -> dict[str, int]:
        """Messages written per topic so far (writer-thread view, approximate while running)."""
        return dict(self._storage.written.counts)

    def losses(self) -> dict[str, dict[str, int]]:
        """
        Return the dropped messages so far.

        Topic -> reason -> count (reasons: queue_full, write_failed, conversion_failed and
        whatever ``count_loss`` was given).
        """
        return self._ledger.snapshot()

    # ---- caller side -------------------------------------------------------------------
    def has_topic(self, topic: str) -> bool:
        """Whether ``topic`` was added."""
        return topic in self._topics_added

    def add_topic(self, topic: str, type_name: str,
                  offered_qos_profiles: list[dict[str, Any]] | None = None,
                  convert: Callable[[bytes], bytes] | None = None) -> None:
        """
        Register a topic (once). The schema is assembled now so a bad type fails here.

        ``convert`` (optional) makes each written message the stored ``type_name`` one, on the
        writer thread (e.g. ``image_compression``); a ValueError drops it as conversion_failed.
        """
        type_name = full_type_name(type_name)
        message_definition(type_name)  # raises LookupError if the .msg files are missing
        with self._lock:
            self._check_open()
            if topic in self._topics_added:
                return
            self._topics_added.add(topic)
            self._queue.put(AddTopic(TopicInfo(topic, type_name, list(offered_qos_profiles or []),
                                               type_hash(type_name)), convert))

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> bool:
        """
        Queue one serialized message of a registered topic; never blocks.

        ``log_time_ns`` is the clock at arrival; it is kept as ``publish_time`` unless one is
        given, and with ``monotonic_log_time`` the stored log time is made monotonic. Returns
        False when the message was dropped (queue full, or the writer failed): counted in
        ``losses()``.
        """
        if topic not in self._topics_added:
            raise KeyError(f"topic {topic!r} was not added to the bag")
        jump = None
        dropped = ""
        with self._lock:
            self._check_open()
            self._received += 1
            clock = int(log_time_ns)
            publish = clock if publish_time_ns is None else int(publish_time_ns)
            log = clock
            if self._timeline is not None:
                log, jump = self._timeline(clock)
            if self.error is not None:
                dropped = WRITE_FAILED
            elif not self._queue.offer(topic, data, log, publish):
                dropped = QUEUE_FULL
            if dropped:
                self._ledger.add(topic, dropped, 1)
        if jump is not None:
            self._warn_once(("clock_jump", str(len(self.clock_jumps))), jump.describe())
        if dropped == QUEUE_FULL:
            self._warn_once((topic, QUEUE_FULL),
                            f"{topic}: the writer queue is full ({self.max_queue_bytes} B): "
                            "dropping messages (counted; the disk or compression is too slow)")
        return not dropped

    def count_loss(self, topic: str, reason: str, count: int = 1) -> None:
        """
        Add messages of ``topic`` lost for ``reason`` before they reached ``write()``.

        They are reported with the writer's own drops in ``losses()`` and the bag's metadata.
        """
        self._ledger.add(topic, reason, count)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP Metadata record (string key/values) right away."""
        with self._lock:
            self._check_open()
            self._queue.put(AddMetadata(name, {str(k): str(v) for k, v in data.items()}))

    def flush(self, timeout: float | None = None) -> bool:
        """Write everything queued so far and cut the chunk; True when done within timeout."""
        done = threading.Event()
        with self._lock:
            if self._closed:
                return True
            self._queue.put(Barrier(done))
        return self._thread.wait(done, timeout)

    def close(self, timeout: float | None = 30.0) -> None:
        """
        Drain the queue, write the final metadata.yaml, finish the MCAP (summary, footer).

        Idempotent, and a second caller (another thread, an atexit handler) waits until the
        first one's close is done. A KeyboardInterrupt meanwhile is held until the bag is
        finished, then raised. The first caller gets ``BagWriteError`` if writing had failed
        (the bag then holds what was written before the failure, ``losses()`` counts the rest).
        """
        with self._lock:
            first = self._close_request is None
            if first:
                self._closed = True
                self._close_request = Barrier(threading.Event(), close=True)
                self._queue.put(self._close_request)
            done = self._close_request.done
        deadline = None if timeout is None else time.monotonic() + timeout
        interrupted = False
        while True:
            # A second Ctrl-C (or the SIGINT ``ros2 launch`` forwards to a process group that
            # already got one) must not abandon a bag half finished: hold it until done.
            try:
                self._thread.wait(done, None if deadline is None else deadline - time.monotonic())
                self._thread.join(None if deadline is None
                                  else max(0.0, deadline - time.monotonic()))
                break
            except KeyboardInterrupt:
                interrupted = True
        _OPEN_WRITERS.discard(self)
        if first and self.error is not None:
            raise BagWriteError(f"bag writer for {self.mcap_path} failed: "
                                f"{describe_os_error(self.error)}") from self.error
        if interrupted:
            raise KeyboardInterrupt  # delivered now that the bag is finished

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"bag {self.bag_dir} is closed")
