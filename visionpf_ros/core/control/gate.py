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
The controller's input gate: which odometry and line features it takes, ROS-free.

Odometry and frames with non-finite values, confidences outside [0, 1], |rho| above
``rho_limit``, stamps more than ``future_stamp_tolerance`` after now and stamps older than
the last accepted one are ignored, with the reason; a frame whose confidence is below
``confidence_threshold`` (or 0, or NaN) is accepted as "no line". Odometry in unexpected
frames is reported once per frame pair (and still used).

Docs: docs/controller.md ("Safety and bad input").
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the settings' module composes this one
    from .supervisor import SupervisorSettings


@dataclass(frozen=True)
class FrameVerdict:
    """What the gate decided about one frame."""

    rejected: str | None = None  # why the frame is ignored (None: accepted)
    no_line: bool = False        # accepted as "no line in view"


class InputGate:
    """Accept or reject odometry and frames; remembers the newest accepted stamps."""

    def __init__(self, settings: SupervisorSettings) -> None:
        self.settings = settings  # replaced on reconfiguration
        self._frames_warned: set[tuple[str, str]] = set()
        self.reset()

    def reset(self) -> None:
        """Forget the accepted stamps (the clock went backwards)."""
        self._odometry_stamp: float | None = None
        self._frame_stamp: float | None = None

    @property
    def odometry_stamp(self) -> float | None:
        """Stamp [s] of the newest accepted odometry."""
        return self._odometry_stamp

    @property
    def frame_stamp(self) -> float | None:
        """Stamp [s] of the newest accepted frame, valid or no-line."""
        return self._frame_stamp

    def check_odometry_frames(self, frame_id: str, child_frame_id: str) -> str | None:
        """Warn the first time odometry comes in frames other than the expected ones."""
        settings, pair = self.settings, (frame_id, child_frame_id)
        if pair == (settings.odometry_frame, settings.base_frame) or pair in self._frames_warned:
            return None
        self._frames_warned.add(pair)
        return (f"odometry in frame '{frame_id}' -> '{child_frame_id}', expected "
                f"'{settings.odometry_frame}' -> '{settings.base_frame}' (odometry_frame, "
                "base_frame): using its twist as the body twist (reported once)")

    def admit_odometry(self, stamp: float, v: float, w: float, now: float) -> str | None:
        """Return None and take ``stamp`` as the newest if the twist is usable, else why not."""
        if not (math.isfinite(v) and math.isfinite(w)):
            return f"odometry with non-finite twist (v={v}, w={w}): ignored"
        if not math.isfinite(stamp):
            return f"odometry with non-finite stamp {stamp}: ignored"
        future = self._from_future(stamp, now, "odometry")
        if future is not None:
            return future
        if self._odometry_stamp is not None and stamp < self._odometry_stamp:
            return (f"odometry stamp went backwards by {self._odometry_stamp - stamp:.3f} s: "
                    "ignored")
        self._odometry_stamp = stamp
        return None

    def admit_frame(self, stamp: float, rho: float, theta: float, confidence: float,
                    now: float, kappa: float = 0.0) -> FrameVerdict:
        """Decide about a frame; an accepted one (valid or no-line) becomes the newest."""
        settings = self.settings
        if not math.isfinite(stamp):
            return FrameVerdict(f"line features with non-finite stamp {stamp}: ignored")
        if not math.isnan(confidence) and not 0.0 <= confidence <= 1.0:
            return FrameVerdict(f"line features with confidence {confidence} outside [0, 1]: "
                                "ignored")
        future = self._from_future(stamp, now, "line features")
        if future is not None:
            return FrameVerdict(future)
        if self._frame_stamp is not None and stamp < self._frame_stamp:
            return FrameVerdict(f"line features older than the last frame by "
                                f"{self._frame_stamp - stamp:.3f} s: ignored")
        no_line = (not math.isfinite(confidence)
                   or confidence < settings.confidence_threshold or confidence <= 0.0)
        if not no_line and not all(math.isfinite(x) for x in (rho, theta, kappa)):
            return FrameVerdict(f"line features with confidence {confidence} but non-finite "
                                f"(rho={rho}, theta={theta}, kappa={kappa}): ignored")
        if not no_line and abs(rho) > settings.rho_limit:
            return FrameVerdict(f"line features with |rho| = {abs(rho):.3g} above rho_limit "
                                f"{settings.rho_limit} (no camera sees that far; bad "
                                "CameraInfo?): ignored")
        self._frame_stamp = stamp
        return FrameVerdict(no_line=no_line)

    def _from_future(self, stamp: float, now: float, what: str) -> str | None:
        if stamp > now + self.settings.future_stamp_tolerance:
            hint = ("the node's clock reads 0: no /clock received yet (use_sim_time true "
                    "without a simulator?)" if now == 0.0
                    else "clock mismatch? check use_sim_time")
            return f"{what} stamped {stamp - now:.3f} s in the future: ignored ({hint})"
        return None
