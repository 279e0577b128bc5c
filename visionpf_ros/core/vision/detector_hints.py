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
What the line detector node tells its user, and when: the warnings' texts and rules, no ROS.

The node decides nothing here: it asks, and logs what comes back (rate-limited per kind by
``visionpf_ros.core.monitoring.health.WarningThrottle``).
"""
from __future__ import annotations

import math
from typing import Mapping, Optional

from .config import DetectorConfig

WARN_PERIOD = 2.0  # [s] per warning kind
HINT_PERIOD = 30.0  # [s] between camera_height hints: a setting to change, not a fault
# Fast DDS's default shared-memory segment: larger best-effort frames are mostly lost
# across processes without config/fastdds_shm.xml.
SHM_SEGMENT_BYTES = 512 * 1024
# The tracked width may differ by this factor from the configured one without advice: a tape
# seen in a bend, worn or partly shadowed measures some 10 % wider or narrower, and the first
# look finds a tape within it anyway; a wrong camera_height is a larger factor.
HINT_TOLERANCE = 1.25
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"


def camera_height_advice(config: DetectorConfig, implied_height: Optional[float]) -> str:
    """
    Return the advice for the camera height the tracked tape implies ('' if none).

    ``implied_height``: ``FeaturePipeline.camera_height_hint()``, None when the tracked tape
    has the width the configured height gives. Nothing within ``HINT_TOLERANCE``.
    """
    if implied_height is None or (1.0 / HINT_TOLERANCE
                                  < implied_height / config.camera_height < HINT_TOLERANCE):
        return ""
    return (f"the tape is tracked {config.camera_height / implied_height:.2f}x as wide as "
            f"tape_width_m {config.tape_width_m} m gives at camera_height "
            f"{config.camera_height} m: the camera looks about {implied_height:.2f} m above the "
            "floor. Set camera_height (or the camera mount) to it: with a wrong height the "
            "search starts at the wrong width and the evidence expects the wrong tape")


def view_too_small(tape_width_m: float, across_m: float, along_m: float,
                   depth_m: tuple[float, float], widest_m: float, height_factor: float,
                   widths_across: float, widths_along: float) -> str:
    """
    Return the warning for a floor view too small to find a tape ``tape_width_m`` wide.

    ``widest_m``: the widest tape the view holds; ``height_factor``: how many times higher
    the camera must look (at its pitch) for this tape to fit; both rounded to the safe side.
    """
    widest_mm = math.floor(widest_m * 1e3 + 1e-9)
    factor = math.ceil(height_factor * 100.0 - 1e-9) / 100.0
    return (f"the floor view holds too little floor for a {tape_width_m:.3f} m tape: the camera "
            f"sees {across_m:.3f} m of floor across and {along_m:.3f} m along "
            f"({depth_m[0]:.2f}-{depth_m[1]:.2f} m ahead), and the tape needs "
            f"{widths_across:g} widths ({widths_across * tape_width_m:.3f} m) across and "
            f"{widths_along:g} ({widths_along * tape_width_m:.3f} m) along to be found. Use a "
            f"tape at most {widest_mm / 1e3:.3f} m wide (and set tape_width_m to it), or mount "
            f"the camera at least {factor:.2f}x as high or pitched less steeply down "
            "(docs/camera_mount.md)")


class TransportHint:
    """Warn once: large best-effort frames without a Fast DDS profile get lost across processes."""

    def __init__(self) -> None:
        self._given = False

    def check(self, frame_bytes: int, reliability: str, environ: Mapping[str, str]) -> str:
        """Return the warning the first time it applies, else ''."""
        if self._given or frame_bytes <= SHM_SEGMENT_BYTES or reliability != "best_effort":
            return ""
        self._given = True
        if environ.get(PROFILES_VARIABLE):
            return ""
        return (f"{frame_bytes / 1e3:.0f} kB frames received best-effort without a Fast DDS "
                "profile: across processes most are lost; use image_qos_reliability:=reliable "
                f"or {PROFILES_VARIABLE}=<share>/visionpf_ros/config/fastdds_shm.xml")


def incompatible_qos_advice(topics: str, reliability: str) -> str:
    """Return the warning for a camera publisher whose QoS this subscription cannot match."""
    return (f"{topics}: the publisher's QoS is incompatible with this subscription "
            f"(image_qos_reliability={reliability}); a best-effort camera needs "
            "image_qos_reliability:=best_effort")


def dropped_frame(image_topic: str, stamp: float, last: float) -> str:
    """Return the warning for a frame stamped before the last one used."""
    return (f"{image_topic}: frame stamped {stamp:.3f} s, before the last one used "
            f"({last:.3f} s): dropped, tracking kept")


def stamps_restarted(image_topic: str, last: float, stamp: float) -> str:
    """Return the notice for stamps that jumped back (a new run): tracking reset."""
    return f"{image_topic}: stamps restarted ({last:.3f} -> {stamp:.3f} s): tracking reset"
