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
The metadata layer: ``metadata.yaml`` of a bag being written, and its copy in the MCAP (no rclpy).

While recording, metadata.yaml is rewritten atomically after chunks land, at most every
``period`` seconds, with what the file holds in complete chunks: after a kill it never claims
more than the file holds. At close ``write`` runs before the MCAP footer, so a finished file
always has a metadata.yaml that agrees with it; ``closing_records`` are the MCAP Metadata
records written then (losses, clock jumps, and rosbag2's own copy of the metadata).
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable

from . import bag_metadata
from .bag_metadata import TopicInfo
from .loss_ledger import LossLedger
from .storage import Extent
from .timeline import ClockJump


class MetadataFile:
    """metadata.yaml of one bag: the topics, custom_data, and the ledger's losses."""

    def __init__(self, bag_dir: str | os.PathLike[str], file_name: str, period: float,
                 ledger: LossLedger, clock_jumps: Callable[[], list[ClockJump]]):
        self.bag_dir = Path(bag_dir)
        self.file_name = file_name
        self.period = float(period)
        self.custom_data: dict[str, str] = {}  # more custom_data entries (callers add them)
        self.topics: dict[str, TopicInfo] = {}
        self._ledger = ledger
        self._clock_jumps = clock_jumps
        self._written_at = -float("inf")

    def add_topic(self, info: TopicInfo) -> None:
        """List a topic (kept once; the first registration wins)."""
        self.topics.setdefault(info.name, info)

    def build(self, extent: Extent) -> dict[str, Any]:
        """Return the metadata.yaml mapping for a file holding ``extent``."""
        topics = [TopicInfo(t.name, t.type_name, t.offered_qos_profiles, t.type_description_hash,
                            extent.counts.get(t.name, 0)) for t in self.topics.values()]
        return bag_metadata.build_metadata(self.file_name, topics, extent.start_ns,
                                           extent.end_ns, self._custom_data())

    def write(self, extent: Extent, fsync: bool = False) -> dict[str, Any]:
        """Rewrite metadata.yaml (tmp + rename) for ``extent``; return what was written."""
        meta = self.build(extent)
        bag_metadata.write_metadata_file(self.bag_dir, meta, fsync=fsync)
        self._written_at = time.monotonic()
        return meta

    def write_if_due(self, extent: Extent) -> None:
        """Rewrite metadata.yaml if the last write is ``period`` old."""
        if time.monotonic() - self._written_at >= self.period:
            self.write(extent)

    def closing_records(self, meta: dict[str, Any]) -> list[tuple[str, dict[str, str]]]:
        """MCAP Metadata records for the end of the file, ``meta`` being the final metadata."""
        records = []
        losses = self._ledger.snapshot()
        if losses:
            records.append((bag_metadata.LOSSES_METADATA_NAME,
                            {t: bag_metadata.flow_yaml(r) for t, r in losses.items()}))
        jumps = self._clock_jumps()
        if jumps:
            records.append((bag_metadata.CLOCK_JUMPS_METADATA_NAME,
                            {str(i): bag_metadata.flow_yaml(j.as_dict())
                             for i, j in enumerate(jumps)}))
        # rosbag2_storage_mcap stores the bag metadata in the file too, so it stands alone.
        records.append(("rosbag2", {
            "serialized_metadata": bag_metadata.dump_metadata(meta["rosbag2_bagfile_information"]),
            "ROS_DISTRO": "jazzy"}))
        return records

    def _custom_data(self) -> dict[str, str]:
        data = dict(self.custom_data)
        data[bag_metadata.LOSSES_KEY] = bag_metadata.flow_yaml(self._ledger.snapshot())
        jumps = [j.as_dict() for j in self._clock_jumps()]
        if jumps:
            data[bag_metadata.CLOCK_JUMPS_KEY] = bag_metadata.flow_yaml(jumps)
        return data
