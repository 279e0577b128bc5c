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

"""The interface of the tape finder: the floor view, the prior, the result, the track."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FloorView:
    """The floor seen from above, metric, with the same scale in both axes.

    Pixel (col u, row v) is the floor point (x, y) = (origin_x - v * mpx, origin_y - u * mpx):
    image up is forward, image left is left (the downward camera's convention).
    """

    image: np.ndarray
    valid: np.ndarray
    metres_per_px: float
    origin_m: tuple[float, float]

    def to_floor(self, uv: np.ndarray) -> np.ndarray:
        """Map (N, 2) pixel coordinates (u, v) to (N, 2) floor points (x, y) in metres."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        ox, oy = self.origin_m
        return np.column_stack((ox - uv[:, 1] * self.metres_per_px,
                                oy - uv[:, 0] * self.metres_per_px))

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """Map (N, 2) floor points (x, y) in metres to (N, 2) pixel coordinates (u, v)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        ox, oy = self.origin_m
        return np.column_stack(((oy - xy[:, 1]) / self.metres_per_px,
                                (ox - xy[:, 0]) / self.metres_per_px))


@dataclass(frozen=True)
class TapePrior:
    """What is expected of the tape: priors order the search, they never gate it."""

    width_m: float | None = None
    polarity: str = 'auto'
    channel: str = 'auto'


@dataclass(frozen=True)
class TapeCurve:
    """The tape one frame found: ordered centre points along travel and its evidence."""

    points_m: np.ndarray
    width_m: float
    confidence: float
    ends_in_view: bool
    polarity: str
    channel: str
    evidence: tuple[float, ...]


@dataclass(frozen=True)
class Track:
    """The tracker's state between frames (immutable; None means no track)."""

    points_m: np.ndarray
    width_m: float
    polarity: str
    channel: str
    frames: int = 1
    misses: int = 0


@dataclass(frozen=True)
class Tuning:
    """Every constant of the tape finder."""

    min_width_px: float = 3.0
    max_width_fraction: float = 0.25


TUNING = Tuning()


def find_tape(view: FloorView, prior: TapePrior, track: Track | None, tuning: Tuning = TUNING,
              forward_hint: float = 0.0) -> tuple[TapeCurve | None, Track | None, str]:
    """Find the tape in a floor view (None and a reason when there is none); the new track."""
    raise NotImplementedError('find_tape: under construction (issue 28)')
