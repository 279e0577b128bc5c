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
rosbag2 ``metadata.yaml`` (version 9, as ``ros2 bag record -s mcap`` writes it on Jazzy).

Also QoS dicts, and the custom_data keys for losses and clock jumps.
"""
from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

ROSBAG2_VERSION = 9
STORAGE_IDENTIFIER = "mcap"
SERIALIZATION_FORMAT = "cdr"
METADATA_FILE = "metadata.yaml"
INFINITE_DURATION = {"sec": 9223372036, "nsec": 854775807}  # rmw's "unspecified/infinite"


def qos_dict(history: str = "keep_last", depth: int = 10, reliability: str = "reliable",
             durability: str = "volatile", deadline_ns: int | None = None,
             lifespan_ns: int | None = None, liveliness: str = "automatic",
             liveliness_lease_duration_ns: int | None = None,
             avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """One offered QoS profile in the v9 layout (lowercase policy names, durations sec/nsec)."""
    def duration(ns: int | None) -> dict[str, int]:
        if ns is None or ns <= 0 or ns >= 2**63 - 1:
            return dict(INFINITE_DURATION)
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    return {
        "history": history, "depth": int(depth), "reliability": reliability,
        "durability": durability, "deadline": duration(deadline_ns),
        "lifespan": duration(lifespan_ns), "liveliness": liveliness,
        "liveliness_lease_duration": duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def qos_profiles_yaml(profiles: list[dict[str, Any]]) -> str:
    """Return the string rosbag2 stores in an MCAP channel's ``offered_qos_profiles`` metadata."""
    if not profiles:
        return ""
    return yaml.safe_dump(profiles, default_flow_style=False, sort_keys=False).strip()


@dataclass
class TopicInfo:
    """One topic of a bag: name, type, offered QoS, type hash and message count."""

    name: str
    type_name: str  # pkg/msg/Type
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


def build_metadata(file_name: str, topics: list[TopicInfo], start_ns: int | None,
                   end_ns: int | None, custom_data: dict[str, str] | None = None,
                   compression_format: str = "", compression_mode: str = "") -> dict[str, Any]:
    """
    ``rosbag2_bagfile_information`` for a single-file MCAP bag.

    Compression here means rosbag2's file/message compression; MCAP chunk compression is
    internal to the storage file and is reported as none, exactly as rosbag2 does.
    """
    count = sum(t.message_count for t in topics)
    start = int(start_ns) if start_ns is not None and count else 0
    duration = max(0, int(end_ns) - start) if end_ns is not None and count else 0
    return {"rosbag2_bagfile_information": {
        "version": ROSBAG2_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {
                "name": t.name, "type": t.type_name,
                "serialization_format": SERIALIZATION_FORMAT,
                "offered_qos_profiles": t.offered_qos_profiles,
                "type_description_hash": t.type_description_hash,
            }, "message_count": t.message_count}
            for t in topics
        ],
        "compression_format": compression_format,
        "compression_mode": compression_mode,
        "relative_file_paths": [file_name],
        "files": [{
            "path": file_name,
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": duration},
            "message_count": count,
        }],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": "jazzy",
    }}


def dump_metadata(metadata: dict[str, Any]) -> str:
    """Return the YAML text of a metadata mapping, as metadata.yaml holds it."""
    return yaml.safe_dump(metadata, default_flow_style=False, sort_keys=False)


def fsync_directory(path: str | os.PathLike[str]) -> None:
    """Make a rename or a new file in ``path`` durable (the directory entry itself)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_metadata_file(bag_dir: str | os.PathLike[str], metadata: dict[str, Any],
                        fsync: bool = False) -> Path:
    """
    Write metadata.yaml atomically (tmp + rename): a crash leaves the old or the new file.

    With ``fsync`` the new content and the rename also survive a power loss.
    """
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    data = dump_metadata(metadata).encode("utf-8")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            if fsync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()  # a half-written tmp must not take the space the next try needs
        raise
    if fsync:
        fsync_directory(path.parent)
    return path


def load_metadata_file(bag_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Build the ``rosbag2_bagfile_information`` mapping of a bag's metadata.yaml."""
    path = Path(bag_dir) / METADATA_FILE
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or "rosbag2_bagfile_information" not in data:
        raise ValueError(f"{path} is not a rosbag2 metadata file")
    return data["rosbag2_bagfile_information"]


# custom_data keys of metadata.yaml (values are YAML flow text: custom_data is str -> str)
LOSSES_KEY = "visionpf_ros.losses"
CLOCK_JUMPS_KEY = "visionpf_ros.clock_jumps"
# MCAP Metadata records: the run's provenance (at the start), losses and clock jumps (at close)
RUN_METADATA_NAME = "visionpf_ros.run"
LOSSES_METADATA_NAME = "visionpf_ros.losses"
CLOCK_JUMPS_METADATA_NAME = "visionpf_ros.clock_jumps"


def flow_yaml(value: Any) -> str:
    """One-line YAML of a small mapping or list (for custom_data and MCAP metadata values)."""
    return yaml.safe_dump(value, default_flow_style=True, sort_keys=True, width=1 << 30).strip()


def losses_from_metadata(info: dict[str, Any]) -> dict[str, dict[str, int]]:
    """
    Per-topic dropped-message counts a bag's metadata reports (``{}`` if none).

    ``info`` is the ``rosbag2_bagfile_information`` mapping (``load_metadata_file``).
    """
    text = (info.get("custom_data") or {}).get(LOSSES_KEY, "")
    value = yaml.safe_load(text) if text else {}
    return value if isinstance(value, dict) else {}
