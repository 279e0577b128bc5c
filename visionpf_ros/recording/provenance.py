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
Where a bag comes from: package version, git revision, run parameters (no rclpy).

``default_run_metadata`` is the ``visionpf_ros.run`` MCAP Metadata record the writer stores at
the start of the file; ``library_identifier`` is the MCAP header's library string.
"""
from __future__ import annotations

import os
import subprocess
import time
from importlib.metadata import PackageNotFoundError, version as installed_version
from pathlib import Path
from typing import Any, Mapping


def package_version() -> str:
    """Return ``visionpf_ros.__version__``, else "unknown"."""
    try:
        from visionpf_ros import __version__
        return str(__version__)
    except Exception:  # noqa: BLE001
        return "unknown"


def library_identifier() -> str:
    """Return the MCAP header's library string: package and mcap versions."""
    try:
        mcap = installed_version("mcap")
    except PackageNotFoundError:
        mcap = "unknown"
    return f"visionpf_ros-{package_version()}; mcap-python-{mcap}"


def git_revision(cwd: str | os.PathLike[str] | None = None) -> str:
    """``git rev-parse HEAD`` of the source tree (or ``cwd``), else "unknown"."""
    where = Path(cwd) if cwd is not None else Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                             text=True, timeout=5.0, check=True)
        rev = out.stdout.strip()
        return rev if rev else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def default_run_metadata(parameters_yaml: str = "", seed: int | None = None,
                         extra: Mapping[str, Any] | None = None) -> dict[str, str]:
    """Provenance stored as the ``visionpf_ros.run`` MCAP Metadata record (all values strings)."""
    meta = {
        "package": "visionpf_ros",
        "package_version": package_version(),
        "git_revision": git_revision(),
        "parameters_yaml": parameters_yaml,
        "seed": "unknown" if seed is None else str(int(seed)),
        "created_unix_ns": str(time.time_ns()),
    }
    for key, value in (extra or {}).items():
        meta[str(key)] = value if isinstance(value, str) else repr(value)
    return meta
