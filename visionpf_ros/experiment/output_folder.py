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
One run per output folder: an exclusive lock on ``<output>/.lock`` while the run writes there.

Two experiments (or sweeps) given the same ``--output`` would overwrite each other's bags and
rows; the second one is refused instead. The operating system releases the lock when the
process ends, however it ends, so a crashed run never leaves a folder locked. Plain Python.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import IO

LOCK_NAME = ".lock"


class OutputFolderInUse(RuntimeError):
    """Another live process holds the folder."""


def claim_output_folder(folder: Path, tool: str) -> IO[str]:
    """
    Create ``folder`` if needed and return the open lock file that holds it for this process.

    Keep the file open for as long as the run writes into the folder. Raise
    :class:`OutputFolderInUse` naming the holder when another process has it.
    """
    folder.mkdir(parents=True, exist_ok=True)
    handle = open(folder / LOCK_NAME, "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        raise OutputFolderInUse(f"output folder {folder} is in use by {holder}: wait for it to "
                                "finish or give another --output") from None
    handle.seek(0)
    handle.truncate()
    handle.write(f"{tool} (pid {os.getpid()})\n")
    handle.flush()
    return handle
