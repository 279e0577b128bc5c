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
Faults for the recording tests: a really full (small) filesystem, a read-only one.

A small tmpfs is mounted when the test may mount (root in a container that allows it). Otherwise
the full disk is a file-size limit (RLIMIT_FSIZE: writes past it fail with EFBIG, which the
writer treats as a full disk) applied to a child process, and a read-only folder is chmod 0555
(which does not stop root: those tests are skipped then). VISIONPF_TEST_NO_MOUNT=1 forces the
fallbacks.
"""
from __future__ import annotations

import contextlib
import os
import resource
import signal
import subprocess
from pathlib import Path
from typing import Callable, Iterator, Optional

from _polling import poll


def _mount(target: Path, options: str) -> bool:
    target.mkdir(parents=True, exist_ok=True)
    if os.environ.get("VISIONPF_TEST_NO_MOUNT"):  # exercise the fallbacks
        return False
    try:
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(target)],
                              capture_output=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        return False
    return proc.returncode == 0


def _umount(target: Path) -> None:
    if not poll(lambda: subprocess.run(["umount", str(target)], capture_output=True).returncode
                == 0, 10.0, period=0.05):  # busy: detach it, the tmp folder is per test anyway
        subprocess.run(["umount", "-l", str(target)], capture_output=True)


class FullDisk:
    """A folder that holds at most ``size`` bytes; ``preexec`` limits a child process instead."""

    def __init__(self, root: Path, size: int, mounted: bool):
        self.root = root
        self.size = size
        self.mounted = mounted

    @property
    def kind(self) -> str:
        return f"tmpfs of {self.size} B" if self.mounted else f"RLIMIT_FSIZE {self.size} B"

    def preexec(self) -> Optional[Callable[[], None]]:
        """For subprocess.Popen(preexec_fn=...): the file-size limit when nothing is mounted."""
        if self.mounted:
            return None
        size = self.size

        def limit() -> None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of being killed
            resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))
        return limit


@contextlib.contextmanager
def full_disk(tmp_path: Path, size: int = 2 << 20) -> Iterator[FullDisk]:
    """Mount a small filesystem at ``tmp_path/disk`` (really full once ``size`` bytes are used)."""
    root = tmp_path / "disk"
    mounted = _mount(root, f"size={size},mode=0777")
    try:
        yield FullDisk(root, size, mounted)
    finally:
        if mounted:
            _umount(root)


@contextlib.contextmanager
def read_only_dir(tmp_path: Path) -> Iterator[Optional[Path]]:
    """Make a folder nobody can write in (a read-only tmpfs, else chmod 0555 when not root)."""
    root = tmp_path / "ro"
    if _mount(root, "ro,size=64k"):
        try:
            yield root
        finally:
            _umount(root)
        return
    root.mkdir(parents=True, exist_ok=True)
    if os.geteuid() == 0:  # root writes through 0555
        yield None
        return
    root.chmod(0o555)
    try:
        yield root
    finally:
        root.chmod(0o755)
