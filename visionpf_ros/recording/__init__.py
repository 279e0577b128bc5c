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
Bag recording and reading helpers (no rclpy): rosbag2-style MCAP bags.

Writing: ``BagWriter`` (its layers: ``writer_thread``, ``storage``, ``metadata_file``,
``loss_ledger``, ``disk_reserve``), driven for ``visionpf_ros.nodes.recorder`` by
``session.RecorderSession``. Reading, for plots and metrics: ``read_bag``, ``read_bag_raw``,
``read_run_metadata``, ``scan_bag``, ``recover_bag``. See docs/recording.md.
"""
from .bag_metadata import RUN_METADATA_NAME, load_metadata_file, losses_from_metadata, qos_dict
from .bag_reader import (BagMessage, RawBagMessage, RecoveryError, ScanResult, find_mcap,
                         metadata_from_scan, read_bag, read_bag_raw, read_mcap_metadata,
                         read_run_metadata, recover_bag, scan_bag)
from .bag_writer import BagDirectoryError, BagWriteError, BagWriter
from .msgdefs import full_type_name, message_definition, type_hash
from .provenance import default_run_metadata, git_revision
from .storage import COMPRESSIONS, mcap_file_name
from .timeline import ClockJump, MonotonicLogTime

__all__ = [
    "BagDirectoryError", "BagMessage", "BagWriteError", "BagWriter", "COMPRESSIONS", "ClockJump",
    "MonotonicLogTime", "RUN_METADATA_NAME", "RawBagMessage", "RecoveryError", "ScanResult",
    "default_run_metadata", "find_mcap", "full_type_name", "git_revision", "load_metadata_file",
    "losses_from_metadata", "mcap_file_name", "message_definition", "metadata_from_scan",
    "qos_dict", "read_bag", "read_bag_raw", "read_mcap_metadata", "read_run_metadata",
    "recover_bag", "scan_bag", "type_hash",
]
