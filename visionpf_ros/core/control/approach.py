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
Approach angle delta(rho) of eq. 7 and its derivatives in rho.

    delta(rho) = -s theta_a tanh(k_delta rho),  s = travel sign (+1 forward, -1 backward)

(the paper's (e^{2k rho} - 1)/(e^{2k rho} + 1) is tanh(k rho)). The paper uses
s = sign(v); we use the sign of the *desired* speed v_d, because the robot starts at
rest and sign(v) would make delta jump when v leaves 0 (docs/conventions.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..validation import require_finite, require_positive


@dataclass(frozen=True)
class ApproachAngle:
    theta_a: float = math.pi / 4  # [rad], 0 < theta_a <= pi/2
    k_delta: float = 1.0          # [1/image-plane unit], > 0

    def __post_init__(self) -> None:
        require_positive(k_delta=self.k_delta)
        require_finite(theta_a=self.theta_a)
        if not 0.0 < self.theta_a <= math.pi / 2:
            raise ValueError(f"theta_a must be in (0, pi/2], got {self.theta_a}")

    def evaluate(self, rho: float, travel_sign: float) -> tuple[float, float, float]:
        """(delta, d delta / d rho, d^2 delta / d rho^2) at rho."""
        require_finite(rho=rho)
        if travel_sign not in (1, -1, 1.0, -1.0):
            raise ValueError(f"travel_sign must be +1 or -1, got {travel_sign!r}")
        t = math.tanh(self.k_delta * rho)
        sech2 = 1.0 - t * t
        scale = -travel_sign * self.theta_a
        return (scale * t,
                scale * self.k_delta * sech2,
                scale * self.k_delta ** 2 * (-2.0 * t * sech2))
