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
The controlled stop's speed loop, closed on the measured speed (odometry).

ROS-free. ``laws.braking_law`` tracks the stop's ramp with the model p2 it is given; with
the adapted q4 (8x too large after the paper scenario's convergence) the robot braked at
up to 3.5 m/s^2 for a stop_decel of 1. Here the model of u_com -> v_dot is identified from
the odometry during the stop itself: b = 1 / p2 in v_dot = b u_com by least squares on
the measured accelerations (regressing v_dot on the applied u_com, so odometry noise in
v_dot does not bias it), starting from the smaller of the nominal p2 and the estimate q4
(the cautious side: too small a p2 brakes too softly at first, never too hard). Not from
the paper; docs/controller.md, "The controlled stop".
"""
from __future__ import annotations

import math

from .laws import Estimates, Reference, braking_law
from .robot import RobotParams

# weight of the prior, in odometry intervals at the ramp's own command
PRIOR_SAMPLES = 1.0
# intervals with a smaller applied |u_com| [N m] carry no information on b
MIN_COMMAND = 1e-3


class StopSpeedLoop:
    """The stop's model p2 (as b = 1/p2) learned from (applied u_com, measured v_dot)."""

    def __init__(self) -> None:
        self._sum_ua = 0.0
        self._sum_uu = 0.0
        self._ticks: list[tuple[float, float]] = []   # (tick time, applied u_com)
        self._last_odometry: tuple[float, float] | None = None
        self._prior: float | None = None               # p2 of the prior

    def reset(self) -> None:
        """Forget the identification (a new stop starts from its prior)."""
        self.__init__()

    @property
    def p2(self) -> float | None:
        """Return the model identified so far (None before the stop's first period)."""
        if self._prior is None:
            return None
        return self._sum_uu / self._sum_ua if self._sum_ua > 0.0 else self._prior

    def add_odometry(self, stamp: float, v: float) -> None:
        """Take a measured speed; with the previous one, a measured v_dot for the fit."""
        last, self._last_odometry = self._last_odometry, (stamp, v)
        if last is None or stamp <= last[0] or self._prior is None:
            self._ticks = [t for t in self._ticks if t[0] >= stamp]
            return
        inside = [u for t, u in self._ticks if last[0] <= t < stamp]
        self._ticks = [t for t in self._ticks if t[0] >= stamp]
        if not inside:
            return
        u = sum(inside) / len(inside)
        if abs(u) < MIN_COMMAND:
            return
        a = (v - last[1]) / (stamp - last[0])
        self._sum_ua += u * a
        self._sum_uu += u * u

    def commands(self, now: float, v: float, w: float, ramp: Reference, w_ref: float,
                 est: Estimates, nominal: RobotParams, gain: float,
                 decel: float) -> tuple[float, float]:
        """
        Return (u_com, u_dif) of the stop at ``now``: ``braking_law`` on the identified model.

        The prior: min(nominal p2, q4) and min(nominal p1, q1); ``decel`` sizes its weight.
        """
        if self._prior is None:
            self._prior = min(nominal.p2, est.q4)
            weight = PRIOR_SAMPLES * (self._prior * decel) ** 2
            self._sum_uu, self._sum_ua = weight, weight / self._prior
        p2 = self.p2
        if not (math.isfinite(p2) and p2 > 0.0):  # decelerations of the wrong sign: prior
            p2 = self._prior
        p2 = min(max(p2, 0.05 * self._prior), 20.0 * max(nominal.p2, est.q4))
        model = Estimates(est.gamma, min(nominal.p1, est.q1), est.q2, est.q3, p2)
        return braking_law(v, w, ramp, w_ref, model, nominal, gain)

    def applied(self, now: float, u_com: float) -> None:
        """Note the u_com (after saturation) applied from ``now``."""
        self._ticks.append((now, u_com))
