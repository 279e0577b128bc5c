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
Helpers for the sweep tests: small sweep files and a closed loop that fails on purpose.

``cli.main(..., closed_loop=FailingClosedLoop())`` gives it to the jobs; the Dask workers
unpickle it by reference to this module: spawned worker processes get the test process's
sys.path, which holds test/.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from visionpf_ros import plugins


def write_spec(folder: Path, name: str = "small", **fields: Any) -> Path:
    """Write a sweep file with short runs near the line (most converge), overridable per field."""
    document = {
        "name": name, "runs": 2, "seed": 0, "duration": 2.0, "fidelity": "core",
        "laws": ["nonadaptive", "adaptive"],
        "factors": {
            "mass_ratio": {"loguniform": [0.5, 2.0]},
            "start_distance": {"uniform": [0.2, 0.8]},
            "start_heading": {"uniform": [-0.6, 0.6]},
        },
    }
    document.update(fields)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return path


# ---- a closed loop with injected failures ---------------------------------------------------
class FailingClosedLoop:
    """The installed closed loop, failing by seed: seed % 3 == 0 raises; 1 gives NaN torques."""

    def validate(self, sim: dict, detector: dict, controller: dict) -> None:
        plugins.closed_loop().validate(sim, detector, controller)

    def run(self, sim: dict, detector: dict, controller: dict,
            wall_timeout: float | None = None):
        """Run by seed: 0 raises, 1 NaN torques, 2 the real closed loop (seed mod 3)."""
        seed = int(sim["seed"])
        if seed % 3 == 0:
            raise RuntimeError(f"injected failure for seed {seed}")
        trace = plugins.closed_loop().run(sim, detector, controller, wall_timeout)
        if seed % 3 == 1:
            trace.torque_left[len(trace.torque_left) // 2] = math.nan
        return trace
