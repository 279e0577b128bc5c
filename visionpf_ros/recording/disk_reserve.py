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
Full-disk behaviour: space held in the bag folder while recording (no rclpy).

The reserve is a hidden file of ``RESERVE_BYTES`` (``.<bag>_0.mcap.reserve``). When a write
fails (disk full) or the bag is finished, it is given back, so that the final metadata.yaml
(tmp + rename) and the MCAP summary still fit. A killed writer leaves it behind: the next
writer and ``recover_bag`` delete it.
"""
from __future__ import annotations

import contextlib
import errno
import os
from pathlib import Path

from .storage import mcap_file_name

RESERVE_BYTES = 64 * 1024


def reserve_file_name(bag_dir: str | os.PathLike[str]) -> str:
    """Return the hidden file holding ``RESERVE_BYTES`` while the bag is being written."""
    return f".{mcap_file_name(bag_dir)}.reserve"


class DiskReserve:
    """Hold ``size`` bytes of disk in ``bag_dir`` until ``release()``."""

    def __init__(self, bag_dir: str | os.PathLike[str], size: int = RESERVE_BYTES):
        self.path = Path(bag_dir) / reserve_file_name(bag_dir)
        self.size = int(size)

    def take(self) -> None:
        """Allocate the space (real blocks, not a sparse file); OSError if it does not fit."""
        fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            try:
                os.posix_fallocate(fd, 0, self.size)
            except (AttributeError, OSError) as exc:
                if isinstance(exc, OSError) and exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL):
                    raise
                os.write(fd, bytes(self.size))  # no fallocate on this filesystem
        finally:
            os.close(fd)

    def release(self) -> None:
        """Give the space back (also a killed writer's left-over reserve); idempotent."""
        with contextlib.suppress(OSError):
            self.path.unlink()
