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
Read rosbag2 MCAP bags without ROS: messages, run metadata, and recovery of killed runs.

Everything here reads the MCAP file as a *stream* (record after record from the start), so a
file whose writer was killed (no summary, no footer, a torn last chunk) reads up to its last
complete record. Messages come out in file order, which for bags written by ``BagWriter`` is
arrival order (log_time non-decreasing per topic).
"""
from __future__ import annotations

import contextlib
import io
import os
import shutil
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, get_chunk_data_stream
from mcap.writer import CompressionType, Writer
import yaml
from mcap_ros2.decoder import DecoderFactory

from . import bag_metadata, cdr_fields
from .bag_metadata import (CLOCK_JUMPS_METADATA_NAME, LOSSES_METADATA_NAME, RUN_METADATA_NAME,
                           TopicInfo)
from .disk_reserve import reserve_file_name
from .storage import mcap_file_name


class BagMessage(NamedTuple):
    """One decoded message of a bag."""

    topic: str
    type_name: str  # pkg/msg/Type
    log_time_ns: int
    msg: Any  # decoded message (attribute access like the rclpy class; uint8[] -> bytes)


class RawBagMessage(NamedTuple):
    """One message of a bag as its serialized CDR bytes."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes  # serialized CDR, as published (rclpy.serialization.deserialize_message takes it)
    publish_time_ns: int


@dataclass
class ScanResult:
    """What a stream scan of an MCAP file found."""

    path: Path
    complete: bool  # footer reached
    error: str = ""  # why reading stopped early (truncation), '' when complete
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)  # topic -> messages
    start_ns: int | None = None
    end_ns: int | None = None

    @property
    def message_count(self) -> int:
        """Messages found, all topics."""
        return sum(self.counts.values())


def find_mcap(bag: str | os.PathLike[str]) -> Path:
    """Return the MCAP file of a bag directory (or the path itself if it is a file)."""
    path = Path(bag)
    if path.is_file():
        return path
    if not path.is_dir():
        raise FileNotFoundError(f"no bag at {path}")
    meta_file = path / bag_metadata.METADATA_FILE
    if meta_file.is_file():
        try:
            files = bag_metadata.load_metadata_file(path).get("relative_file_paths") or []
            for name in files:
                if (path / name).is_file():
                    return path / name
        except (ValueError, OSError):
            pass  # damaged metadata.yaml: fall back to the file name convention
    expected = path / mcap_file_name(path)
    if expected.is_file():
        return expected
    found = sorted(path.glob("*.mcap"))
    if not found:
        raise FileNotFoundError(f"no .mcap file in {path}")
    return found[0]


_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel_id, sequence, log_time, publish_time


class _StreamReaderWithoutIndexes(StreamReader):
    """``StreamReader`` that skips MessageIndex records unparsed (nothing here reads them)."""

    def _read_record(self, opcode: int, length: int) -> Any:
        if opcode == Opcode.MESSAGE_INDEX:
            self._stream.read(length)
            return None
        return super()._read_record(opcode, length)


def _chunk_data(chunk: Chunk) -> bytes:
    """Return a chunk's records, decompressed and checked against its CRC."""
    if chunk.compression not in ("", "zstd"):  # lz4 and others: the library's own path
        stream, _ = get_chunk_data_stream(chunk, validate_crc=True)
        return stream.read(chunk.uncompressed_size)
    data = chunk.data
    if chunk.compression == "zstd":
        import zstandard
        data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise CRCValidationError(expected=chunk.uncompressed_crc, actual=zlib.crc32(data),
                                 record=chunk)
    return data


def _split_chunk(chunk: Chunk) -> list[Any]:
    """
    Return a chunk's Schema, Channel and Message records (``mcap``'s ``breakup_chunk``, faster).

    Messages are sliced out with ``struct`` instead of the library's per-field stream reads;
    like the library, a torn record fails the whole chunk.
    """
    data = _chunk_data(chunk)
    records: list[Any] = []
    pos, end = 0, len(data)
    while pos < end:
        if pos + 9 > end:
            raise EndOfFile()
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        body, pos = pos + 9, pos + 9 + length
        if pos > end:
            raise EndOfFile()
        if opcode == Opcode.MESSAGE:
            if length < 22:
                raise EndOfFile()
            channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(data, body)
            records.append(Message(channel_id=channel_id, log_time=log_time,
                                   data=data[body + 22:pos], publish_time=publish_time,
                                   sequence=sequence))
        elif opcode in (Opcode.CHANNEL, Opcode.SCHEMA):
            stream = ReadDataStream(io.BytesIO(data[body:pos]))
            records.append((Channel if opcode == Opcode.CHANNEL else Schema).read(stream))
    return records


def _iter_records(path: Path, result: ScanResult, emit_chunks: bool = False,
                  fast: bool = False) -> Iterator[Any]:
    """
    Yield the records in file order; stop quietly at a truncated tail, noting why in ``result``.

    With ``emit_chunks`` chunks come out whole (not decompressed): a fast pass for top-level
    records such as Metadata. ``fast``: the same records, chunks split by ``_split_chunk``.
    MessageIndex records are skipped (the summary's indexes are for seeking readers).
    """
    with open(path, "rb") as stream:
        reader = _StreamReaderWithoutIndexes(stream, emit_chunks=emit_chunks or fast,
                                             validate_crcs=True)
        try:
            for top in reader.records:
                for record in (_split_chunk(top) if fast and isinstance(top, Chunk)
                               else (top,)):
                    if isinstance(record, Header):
                        result.header = record
                    elif isinstance(record, Schema):
                        result.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        result.channels[record.id] = record
                    elif isinstance(record, Metadata):
                        result.metadata.append(record)
                    elif isinstance(record, Footer):
                        result.complete = True
                    yield record
        except Exception as exc:  # noqa: BLE001 - any torn record ends the readable part
            result.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    if not result.complete and not result.error:
        result.error = "no footer"


def _iter_messages(bag: str | os.PathLike[str], topics: Iterable[str] | None,
                   result: ScanResult) -> Iterator[tuple[Channel, Schema | None, Message]]:
    wanted = set(topics) if topics is not None else None
    for record in _iter_records(find_mcap(bag), result, fast=True):
        if not isinstance(record, Message):
            continue
        channel = result.channels.get(record.channel_id)
        if channel is None or (wanted is not None and channel.topic not in wanted):
            continue
        yield channel, result.schemas.get(channel.schema_id), record


def read_bag(bag: str | os.PathLike[str],
             topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """
    Yield ``(topic, type_name, log_time_ns, msg)`` for every message (optionally of ``topics``).

    Works on complete bags and on bags of killed runs (reads up to the last complete chunk).
    """
    factory = DecoderFactory()
    decoders: dict[int, Callable[[bytes], Any]] = {}
    result = ScanResult(Path(bag), complete=False)
    for channel, schema, message in _iter_messages(bag, topics, result):
        decoder = decoders.get(channel.id)
        if decoder is None:
            found = factory.decoder_for(channel.message_encoding, schema)
            if found is None:
                raise ValueError(f"cannot decode topic {channel.topic}: encoding "
                                 f"{channel.message_encoding!r}, schema "
                                 f"{schema.encoding if schema else None!r}")
            decoder = decoders[channel.id] = found
        yield BagMessage(channel.topic, schema.name if schema else "", message.log_time,
                         decoder(message.data))


def read_bag_fields(bag: str | os.PathLike[str],
                    topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """
    Like ``read_bag`` but ``msg`` is the tuple of fields ``cdr_fields`` reads for its type.

    Read from the CDR bytes where it can, else through the generic decoder (same values);
    a topic of a type ``cdr_fields`` does not read raises ValueError naming it.
    """
    factory = DecoderFactory()
    decoders: dict[int, Callable[[bytes], Any]] = {}
    result = ScanResult(Path(bag), complete=False)
    for channel, schema, message in _iter_messages(bag, topics, result):
        type_name = schema.name if schema else ""
        if type_name not in cdr_fields.READERS:
            raise ValueError(f"cannot read fields of topic {channel.topic}: type "
                             f"{type_name!r} is none of {sorted(cdr_fields.READERS)}")
        decoder = decoders.get(channel.id)
        if decoder is None:
            found = factory.decoder_for(channel.message_encoding, schema)
            if found is None:
                raise ValueError(f"cannot decode topic {channel.topic}: encoding "
                                 f"{channel.message_encoding!r}")
            decoder = decoders[channel.id] = found
        yield BagMessage(channel.topic, type_name, message.log_time,
                         cdr_fields.fields(type_name, message.data, decoder))


def read_bag_raw(bag: str | os.PathLike[str],
                 topics: Iterable[str] | None = None) -> Iterator[RawBagMessage]:
    """Like ``read_bag`` but yields the serialized CDR bytes (no decoding)."""
    result = ScanResult(Path(bag), complete=False)
    for channel, schema, message in _iter_messages(bag, topics, result):
        yield RawBagMessage(channel.topic, schema.name if schema else "", message.log_time,
                            bytes(message.data), message.publish_time)


def scan_bag(bag: str | os.PathLike[str]) -> ScanResult:
    """Read the whole file once: schemas, channels, metadata records, per-topic counts, times."""
    path = find_mcap(bag)
    result = ScanResult(path, complete=False)
    for record in _iter_records(path, result, fast=True):
        if isinstance(record, Message):
            channel = result.channels.get(record.channel_id)
            if channel is None:
                continue
            result.counts[channel.topic] = result.counts.get(channel.topic, 0) + 1
            t = record.log_time
            result.start_ns = t if result.start_ns is None else min(result.start_ns, t)
            result.end_ns = t if result.end_ns is None else max(result.end_ns, t)
    return result


def read_mcap_metadata(bag: str | os.PathLike[str]) -> dict[str, dict[str, str]]:
    """All MCAP Metadata records by name (a later record of the same name updates the earlier)."""
    out: dict[str, dict[str, str]] = {}
    result = ScanResult(Path(bag), complete=False)
    for record in _iter_records(find_mcap(bag), result, emit_chunks=True):
        if isinstance(record, Metadata):
            out.setdefault(record.name, {}).update(record.metadata)
    return out


def read_run_metadata(bag: str | os.PathLike[str]) -> dict[str, str]:
    """Read the ``visionpf_ros.run`` record: parameters_yaml, seed, package_version, ..."""
    return read_mcap_metadata(bag).get(RUN_METADATA_NAME, {})


def _topics_from_scan(scan: ScanResult) -> list[TopicInfo]:
    topics = []
    for channel in scan.channels.values():
        schema = scan.schemas.get(channel.schema_id)
        qos_text = channel.metadata.get("offered_qos_profiles", "")
        try:
            qos = yaml.safe_load(qos_text) if qos_text else []
        except yaml.YAMLError:
            qos = []
        topics.append(TopicInfo(channel.topic, schema.name if schema else "",
                                qos if isinstance(qos, list) else [],
                                channel.metadata.get("topic_type_hash", ""),
                                scan.counts.get(channel.topic, 0)))
    return topics


def metadata_from_scan(scan: ScanResult, file_name: str | None = None) -> dict[str, Any]:
    """
    ``metadata.yaml`` content rebuilt from the MCAP file (what ``ros2 bag reindex`` does).

    The losses and clock jumps the recorder stored in the file are carried over.
    """
    custom: dict[str, str] = {}
    for record in scan.metadata:
        if record.name == LOSSES_METADATA_NAME:
            custom[bag_metadata.LOSSES_KEY] = bag_metadata.flow_yaml(
                {t: yaml.safe_load(v) for t, v in record.metadata.items()})
        elif record.name == CLOCK_JUMPS_METADATA_NAME:
            custom[bag_metadata.CLOCK_JUMPS_KEY] = bag_metadata.flow_yaml(
                [yaml.safe_load(v) for _, v in sorted(record.metadata.items(),
                                                      key=lambda kv: int(kv[0]))])
    return bag_metadata.build_metadata(file_name or scan.path.name, _topics_from_scan(scan),
                                       scan.start_ns, scan.end_ns, custom or None)


BACKUP_SUFFIX = ".truncated"  # the killed run's original file, kept beside the repaired one
RECOVER_TMP_SUFFIX = ".recover.tmp"  # the copy being written; never read as a bag


class RecoveryError(RuntimeError):
    """The repaired copy did not verify; the original is untouched."""


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _free_backup_name(path: Path) -> Path:
    """``<name>.truncated``, or ``.truncated.1``, ... if an unrelated file holds that name."""
    backup = path.with_name(path.name + BACKUP_SUFFIX)
    k = 0
    while backup.exists() and not _same_file(path, backup):
        k += 1
        backup = path.with_name(f"{path.name}{BACKUP_SUFFIX}.{k}")
    return backup


def _keep_backup(path: Path, backup: Path, stage: Callable[[str], None]) -> None:
    """Make ``backup`` name the original file while ``path`` still does (hard link, else copy)."""
    if backup.exists():  # the link of an interrupted run (same file, see _free_backup_name)
        return
    try:
        os.link(path, backup)
    except OSError:  # no hard links here: copy, then rename into place
        tmp = backup.with_name(backup.name + RECOVER_TMP_SUFFIX)
        shutil.copyfile(path, tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        stage("backup_copied")
        os.replace(tmp, backup)
    bag_metadata.fsync_directory(path.parent)


def recover_bag(bag_dir: str | os.PathLike[str], rewrite_mcap: bool = True,
                on_stage: Callable[[str], None] | None = None) -> ScanResult:
    """
    Make a killed run's bag whole again; return the scan of what survived.

    Rewrites the MCAP file from its readable records with a proper summary and footer (so
    indexed readers, ``ros2 bag play`` and Foxglove open it) and regenerates ``metadata.yaml``
    from the messages actually present. A bag that is already complete only gets its
    metadata.yaml regenerated.

    Never destroys its input, wherever it is interrupted: the copy is written to a temporary
    file in the same folder, fsynced and read back (same messages per topic, same times)
    before anything is renamed; the original is then kept as ``<name>.mcap.truncated`` (a
    hard link made while ``<name>.mcap`` still names it) and the copy renamed over
    ``<name>.mcap`` atomically. So ``<name>.mcap`` always is either the original or the
    verified copy, and running it again after an interrupted run starts from the original.
    (A ``.truncated`` file holding more messages than ``<name>.mcap``, as an interrupted
    repair of older versions left, is taken as the original.)

    ``on_stage(name)`` is called at each step (for tests that kill the repair there).
    """
    stage = on_stage or (lambda _name: None)
    bag_dir = Path(bag_dir)
    try:
        path = find_mcap(bag_dir)
    except FileNotFoundError:
        path = bag_dir / mcap_file_name(bag_dir)
        if not path.with_name(path.name + BACKUP_SUFFIX).is_file():
            raise
    backup = path.with_name(path.name + BACKUP_SUFFIX)
    for stale in path.parent.glob(f".{path.name}.*{RECOVER_TMP_SUFFIX}"):
        stale.unlink()  # the copy of an interrupted repair: only ever a copy
    with contextlib.suppress(OSError):
        (path.parent / reserve_file_name(bag_dir)).unlink()  # a killed writer's spare space
    scan = scan_bag(path) if path.is_file() else ScanResult(path, complete=False)
    stage("scanned")
    if not scan.complete and rewrite_mcap:
        source = path
        if backup.is_file() and not _same_file(backup, path):
            older = scan_bag(backup)
            # The partial copy an older repair left starts like its original but holds less.
            if not path.is_file() or (older.message_count > scan.message_count
                                      and older.start_ns == scan.start_ns):
                source, scan = backup, older
        tmp = path.with_name(f".{path.name}.{os.getpid()}{RECOVER_TMP_SUFFIX}")
        # Like a cleanly closed bag, the file carries its rosbag2 metadata (ros2 bag reads the
        # QoS format version from it).
        info = metadata_from_scan(scan, path.name)["rosbag2_bagfile_information"]
        try:
            _rewrite(source, tmp, {"serialized_metadata": bag_metadata.dump_metadata(info)},
                     stage)
            stage("copied")
            copy = scan_bag(tmp)
            if not (copy.complete and copy.counts == scan.counts
                    and (copy.start_ns, copy.end_ns) == (scan.start_ns, scan.end_ns)):
                raise RecoveryError(
                    f"the repaired copy of {source} does not match it (copy: {copy.counts}, "
                    f"complete={copy.complete}; original: {scan.counts}); original kept")
            stage("verified")
            if source == path:
                _keep_backup(path, _free_backup_name(path), stage)
            stage("backed_up")
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise
        bag_metadata.fsync_directory(path.parent)
        stage("replaced")
        copy.path = path
        scan = copy
    bag_metadata.write_metadata_file(bag_dir, metadata_from_scan(scan, path.name), fsync=True)
    stage("metadata")
    return scan


def _rewrite(src: Path, dst: Path, rosbag2_record: dict[str, str] | None = None,
             stage: Callable[[str], None] = lambda _name: None) -> None:
    """Copy every readable record of ``src`` into a new, complete, fsynced MCAP file ``dst``."""
    result = ScanResult(src, complete=False)
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    copied = 0
    with open(dst, "wb") as out:
        writer: Writer | None = None
        for record in _iter_records(src, result):
            if isinstance(record, Header):
                writer = Writer(out, compression=CompressionType.ZSTD)
                writer.start(profile=record.profile, library=record.library)
                continue
            if writer is None:
                raise ValueError(f"{src} does not start with an MCAP header")
            if isinstance(record, Schema):
                if record.id not in schema_ids:  # other writers repeat schemas per chunk
                    schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                                   record.data)
            elif isinstance(record, Channel):
                if record.id in channel_ids:
                    continue
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                    dict(record.metadata))
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)
                copied += 1
                if copied % 1000 == 0:
                    stage("copying")
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
        if writer is None:
            raise ValueError(f"{src} holds no readable MCAP header")
        if rosbag2_record is not None and not any(m.name == "rosbag2" for m in result.metadata):
            writer.add_metadata("rosbag2", rosbag2_record)
        writer.finish()
        out.flush()
        os.fsync(out.fileno())
