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
The storage layer: one MCAP file of a rosbag2 bag, ``<bag_name>_0.mcap`` (no rclpy).

The ``mcap`` library cuts the chunks: when the open chunk holds more than ``chunk_size``
uncompressed bytes, and at ``cut_chunk()`` (the writer thread calls it when the chunk's first
message is ``flush_period`` old). Every chunk goes straight to the kernel (``UnbufferedFile``:
no user-space buffer), so a SIGKILL loses at most the open chunk. ``durable`` is what the file
holds in complete chunks, ``written`` adds the open chunk; after a failed write
``forget_open_chunk()`` makes ``written`` ``durable`` again and ``cut_back()`` drops a torn chunk.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from mcap.writer import CompressionType, Writer

from . import bag_metadata
from .bag_metadata import TopicInfo
from .msgdefs import message_definition
from .provenance import library_identifier

COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}
MCAP_PROFILE = "ros2"
MIN_CHUNK_SIZE = 1024


def mcap_file_name(bag_dir: str | os.PathLike[str]) -> str:
    """rosbag2 names the storage file after the bag folder: ``<bag_name>_0.mcap``."""
    return f"{Path(bag_dir).resolve().name}_0.mcap"


class UnbufferedFile:
    """Minimal stream API the mcap Writer uses (write/tell/flush/close), no user-space buffer."""

    def __init__(self, path: Path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        """Hand every byte to the kernel before returning."""
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        """Return the file size written so far."""
        return self._pos

    def flush(self) -> None:
        """Do nothing: nothing is buffered here."""

    def fsync(self) -> None:
        """Make what was written survive a power loss."""
        os.fsync(self._fd)

    def truncate(self, size: int) -> None:
        """Cut the file back to ``size`` bytes (drops a torn chunk, frees its space)."""
        os.ftruncate(self._fd, size)
        self._pos = size

    def close(self) -> None:
        """Close the file; idempotent."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class Extent:
    """What (part of) a file holds: messages per topic and the first and last log time."""

    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None

    def add(self, topic: str, log_time: int) -> None:
        """Account one message."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self.start_ns = log_time if self.start_ns is None else min(self.start_ns, log_time)
        self.end_ns = log_time if self.end_ns is None else max(self.end_ns, log_time)

    def copy(self) -> "Extent":
        """Return an independent copy."""
        return Extent(dict(self.counts), self.start_ns, self.end_ns)


class McapStorage:
    """Write one MCAP file with the ros2 profile; used by one thread (the writer thread)."""

    def __init__(self, path: Path, *, compression: str = "zstd", chunk_size: int = 1 << 20,
                 fsync: bool = False,
                 header_metadata: tuple[str, Mapping[str, str]] | None = None):
        """Create the file, write the header (and ``header_metadata``); OSError if it cannot."""
        self.path = path
        self.fsync = fsync
        self.written = Extent()  # in complete chunks and the open one
        self.durable = Extent()  # in complete chunks
        self.messages_written = 0  # sum of written.counts, readable from any thread
        self.open_since: float | None = None  # when the open chunk got its first record
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence = 0
        self._stream = UnbufferedFile(path)
        self._mcap = Writer(self._stream,  # type: ignore[arg-type]
                            chunk_size=int(chunk_size), compression=COMPRESSIONS[compression])
        self._mcap.start(profile=MCAP_PROFILE, library=library_identifier())
        if header_metadata:
            self._mcap.add_metadata(*header_metadata)
        self._durable_pos = self._stream.tell()  # file size after the last complete chunk

    def register(self, info: TopicInfo) -> None:
        """Add the topic's schema (once per type) and channel, as rosbag2_storage_mcap does."""
        schema_id = self._schemas.get(info.type_name)
        if schema_id is None:
            schema_id = self._mcap.register_schema(
                name=info.type_name, encoding="ros2msg",
                data=message_definition(info.type_name).encode("utf-8"))
            self._schemas[info.type_name] = schema_id
        channel_meta = {"offered_qos_profiles":
                        bag_metadata.qos_profiles_yaml(info.offered_qos_profiles)}
        if info.type_description_hash:
            channel_meta["topic_type_hash"] = info.type_description_hash
        self._channels[info.name] = self._mcap.register_channel(
            topic=info.name, message_encoding="cdr", schema_id=schema_id, metadata=channel_meta)
        self.written.counts.setdefault(info.name, 0)
        self.durable.counts.setdefault(info.name, 0)
        self._opened()

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int) -> bool:
        """Add one message; True when this completed a chunk (the library's size limit)."""
        channel_id = self._channels[topic]
        self._sequence += 1
        # Counted first: if the chunk it completes fails, forget_open_chunk() reports it.
        self.written.add(topic, log_time)
        self.messages_written += 1
        self._mcap.add_message(channel_id=channel_id, log_time=log_time, data=data,
                               publish_time=publish_time, sequence=self._sequence & 0xFFFFFFFF)
        if self._stream.tell() != self._durable_pos:  # the library wrote out the chunk
            self._landed()
            return True
        self._opened()
        return False

    def cut_chunk(self) -> None:
        """Finish the open chunk (if it holds anything) and write it out."""
        if self.open_since is not None:
            self._mcap.flush()  # finalize the chunk + its message indexes, write them out
            self._landed()

    def forget_open_chunk(self) -> dict[str, int]:
        """After a failed write: forget the open chunk; return its messages per topic (lost)."""
        lost = {t: n - self.durable.counts.get(t, 0) for t, n in self.written.counts.items()}
        self.written = self.durable.copy()
        self.messages_written = sum(self.written.counts.values())
        self.open_since = None
        return {t: n for t, n in lost.items() if n > 0}

    def cut_back(self) -> None:
        """Cut the file back to its last complete record (a torn chunk would only take space)."""
        self._stream.truncate(self._durable_pos)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP Metadata record now (the library puts it outside the chunks)."""
        self._mcap.add_metadata(name, dict(data))
        self._durable_pos = self._stream.tell()  # a complete record: keep it on a cut back

    def finish(self) -> None:
        """Write the summary and the footer, then close the file."""
        self._mcap.finish()
        self.sync()
        self.close()

    def sync(self) -> None:
        """With ``fsync``: make what was written so far survive a power loss."""
        if self.fsync:
            self._stream.fsync()

    def close(self) -> None:
        """Close the file as it is (idempotent)."""
        self._stream.close()

    def _opened(self) -> None:
        if self.open_since is None:
            self.open_since = time.monotonic()

    def _landed(self) -> None:
        self.sync()
        self._durable_pos = self._stream.tell()
        self.open_since = None
        self.durable = self.written.copy()
