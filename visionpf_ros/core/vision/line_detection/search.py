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

"""What a search over the hypotheses (channel, polarity) keeps: hypotheses, candidates, lines."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np

from .config import LineMeasurement


GOOD_ENOUGH = 0.9       # a hypothesis this confident ends the search (auto polarity / channel)
# a candidate this parallel to a line found (and near it) runs along it: on_line
_ON_LINE = math.radians(3.0)


@dataclass(frozen=True)
class Hypothesis:
    """A contrast channel and the tape's polarity in it."""

    # gray, red, green, blue, chroma1, chroma2, colour (projection)
    channel: str
    polarity: str                      # dark / light
    projection: tuple[float, ...] = ()  # colour: weights of the channels (image order) and offset


@dataclass
class Candidate:
    centre: np.ndarray                 # point on the line, undistorted full-res px
    direction: np.ndarray              # unit vector (sign arbitrary)
    support: float                     # px


@dataclass(frozen=True)
class BesideLine:
    """A line found already, beside which a look searches for a tape at least ``width`` wide."""

    width: float                       # [px]
    centre: np.ndarray                 # the line's, undistorted full-res px
    direction: np.ndarray
    colour: bool = False               # the chroma hypotheses too


@dataclass
class HypothesisFront:
    """A hypothesis after its cheap stages."""

    score: float   # the longest support its components could give [px] (ranks hypotheses)
    back: Callable[[list], "FoundLine | LineMeasurement"]  # its expensive stages (runners_up list)


@dataclass
class FoundLine:
    """One hypothesis's line, before the direction of travel is resolved."""

    hyp: Hypothesis
    centre: np.ndarray
    direction: np.ndarray
    proj: np.ndarray                   # inliers' positions along the line [px]
    support: float
    confidence: float
    diag: dict
    # colour frames: samples (tape colour, floor colour) when first asked (most frames never ask)
    colour_sampler: Callable[[], tuple | None] | None = None
    # whether a parallel line of the same width and contrast runs beside it, or a grid of them
    # crosses it (new lines only)
    twin_check: Callable[[], bool] | None = None
    twin: bool | None = None
    # a convincing line that ends inside the image: its hypothesis's other candidates, to finish
    # when a longer line is looked for, as (support, finish)
    alternatives: list = field(default_factory=list)

    @property
    def profile_colours(self) -> tuple | None:
        """(tape colour, floor colour) on colour frames, else None."""
        return None if self.colour_sampler is None else self.colour_sampler()

    def has_twin(self) -> bool:
        """Whether it has a parallel twin or crosses a grid: floor structure (checked once)."""
        if self.twin is None:
            self.twin = self.twin_check is not None and self.twin_check()
        return self.twin


class DetectionPass(NamedTuple):
    """One detection pass: its measurement, and what the width search and tracking need of it."""

    measurement: LineMeasurement
    measured_by: Hypothesis | None = None   # hypothesis of its most confident line examined
    # (rho, theta unwrapped, hypothesis) of a reported line: the tracking state it leaves once
    # the width search accepts it
    track: tuple[float, float, Hypothesis] | None = None


def on_line(cand: Candidate, line: BesideLine, distance: float) -> bool:
    """Whether the candidate runs along ``line``: within ``distance`` [px] and _ON_LINE."""
    normal = np.array([-line.direction[1], line.direction[0]])
    return (abs(float((cand.centre - line.centre) @ normal)) <= distance
            and abs(float(cand.direction @ normal)) <= math.sin(_ON_LINE))


@dataclass
class PassSearch:
    """One pass's search over the hypotheses: the best line so far and what is left to try."""

    best: FoundLine | None = None
    first_failure: LineMeasurement | None = None
    tried: int = 0
    # (support, finish) of the candidates after each hypothesis's choice
    runners_up: list = field(default_factory=list)
    lines: list = field(default_factory=list)   # every line examined (FoundLine)
    new_line: bool = True   # no tracked line: a line with a parallel twin convinces no one
    # tracking: whether a line continues the tracked one; such a line ends the search with
    # min_confidence (the configured one) instead of GOOD_ENOUGH
    continues: Callable[[FoundLine], bool] | None = None
    min_confidence: float = 0.0
    # (line, whether it continues the tracked one): done is asked several times per line
    _continuing: tuple[FoundLine, bool] | None = None

    @property
    def done(self) -> bool:
        """Whether a convincing line ends the search."""
        best = self.best
        if best is None:
            return False
        if best.confidence >= GOOD_ENOUGH:
            return not (self.new_line and best.has_twin())
        if self.continues is None or best.confidence < self.min_confidence:
            return False
        if self._continuing is None or self._continuing[0] is not best:
            self._continuing = (best, self.continues(best))
        return self._continuing[1]

    def consider(self, found: FoundLine | LineMeasurement) -> bool:
        """Keep ``found`` if it is the best line so far (or the first failure); return done."""
        if isinstance(found, LineMeasurement):
            self.first_failure = self.first_failure or found
            return self.done
        self.lines.append(found)
        if self.best is None or found.confidence > self.best.confidence:
            self.best = found
        return self.done
