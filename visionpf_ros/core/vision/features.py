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
The features of one frame, as the detector sends them and the controller reads them.

One value type for ``line_features`` and ``curve_features`` (the message layouts are in
``visionpf_ros/nodes/messages.py`` and the README's topic table) and the one definition of
"no line": rho = theta = NaN, confidence 0 (a curve's kappa and covariance NaN too). The
detector node, the controller node and the sweep's closed loop without DDS all go through it,
so the three read a frame the same way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

from .config import CurveMeasurement, LineMeasurement

NAN3X3 = (math.nan,) * 9


@dataclass(frozen=True)
class Features:
    """
    The tape in one frame: (rho, theta) of the physical camera, a confidence in [0, 1].

    ``kappa``: the image-plane curvature of the tape's tangent at its point nearest the optical
    axis (``curve_features``; 0 for ``line_features``, a straight line). ``covariance``: of
    (rho, theta, kappa), row-major 3 x 3 (``curve_features`` only). ``path_end``: the tape ends
    before that point. Values read from a message are kept as they came: :attr:`found` says
    whether they describe a line; the controller's own checks reject implausible ones.
    """

    rho: float
    theta: float
    confidence: float
    kappa: float = 0.0
    covariance: Optional[tuple[float, ...]] = None
    path_end: bool = False

    @property
    def found(self) -> bool:
        """Tell whether these features describe a line: confidence > 0 and finite rho, theta."""
        return self.confidence > 0.0 and math.isfinite(self.rho) and math.isfinite(self.theta)

    @staticmethod
    def none(curve: bool = False, path_end: bool = False) -> "Features":
        """Return "no line": NaN, NaN, confidence 0 (a curve's kappa and covariance NaN)."""
        if curve:
            return Features(math.nan, math.nan, 0.0, math.nan, NAN3X3, path_end)
        return NO_LINE

    @staticmethod
    def of_line(measurement: LineMeasurement) -> "Features":
        """Return a line detector's measurement as ``line_features``."""
        if not measurement.found:
            return NO_LINE
        return Features(measurement.rho, measurement.theta, measurement.confidence)

    @staticmethod
    def of_curve(measurement: CurveMeasurement) -> "Features":
        """Return a curvature estimator's measurement as ``curve_features``."""
        if not measurement.valid:
            return Features.none(curve=True, path_end=measurement.path_end)
        cov: Sequence[float] = measurement.covariance.ravel()
        return Features(measurement.rho, measurement.theta, measurement.confidence,
                        measurement.kappa, tuple(float(c) for c in cov), measurement.path_end)


NO_LINE = Features(math.nan, math.nan, 0.0)
