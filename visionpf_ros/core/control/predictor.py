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
Feature predictor: (rho, theta) of the virtual centred camera between camera frames.

Propagated from the measured twist with the feature dynamics of eq. 3-4
(``interaction.feature_rates``).

Odometry is a zero-order hold: the twist of a sample holds from its stamp until the next
sample. Over one such segment of length dt at constant (v, w) the features evolve exactly:

    theta(t + dt) = theta - w dt
    rho(t + dt)   = rho + gamma v (cos(theta - w dt) - cos(theta)) / w
                  = rho + gamma v dt sin(theta - w dt / 2) sinc(w dt / 2)

that is, rho moves by gamma times the robot's chord (``robot.arc_chord``) across the
line; the second form has no cancellation for small w.

A new frame re-anchors the prediction at its capture time (the image stamp), and the
odometry received since then is replayed, so a frame that arrives late is used correctly.

Curved paths: a frame may carry the image-plane curvature kappa of the path at the nearest
point. The path is then propagated as its osculating circle (exact on arcs, curvature held
constant; ``interaction.features_seen_from``); kappa = 0 is the straight-line code above.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

from .interaction import features_seen_from
from .robot import arc_chord
from ..validation import require_finite, require_positive


def propagate(rho: float, theta: float, v: float, w: float, dt: float,
              gamma: float, kappa: float = 0.0) -> tuple[float, float]:
    """
    Exact features after dt [s] at constant twist (v, w); dt may be negative.

    For a path of constant image-plane curvature kappa (an arc) when kappa != 0.
    """
    half, sinc = arc_chord(w, dt)
    if kappa == 0.0:
        return rho + gamma * v * dt * math.sin(theta - half) * sinc, theta - 2.0 * half
    chord = gamma * v * dt * sinc  # the robot's chord in image-plane units, anchor axes
    rho_new, theta_new = features_seen_from(rho, theta, kappa, chord * math.cos(half),
                                            chord * math.sin(half))
    return rho_new, theta_new - 2.0 * half


@dataclass(frozen=True)
class Anchor:
    """The frame the prediction starts from."""

    stamp: float  # [s], capture time of the frame
    rho: float
    theta: float
    kappa: float = 0.0  # image-plane curvature at the nearest point


class FeaturePredictor:
    """
    Latency-compensating feature predictor.

    ``history`` [s] is how much odometry is kept before the newest anchor, so that a frame
    up to that much older than the newest odometry can still be replayed.
    """

    def __init__(self, gamma: float, history: float = 2.0) -> None:
        require_positive(gamma=gamma, history=history)
        self._gamma = gamma
        self.history = history
        self._stamps: list[float] = []
        self._twists: list[tuple[float, float]] = []
        self._anchor: Anchor | None = None

    @property
    def gamma(self) -> float:
        return self._gamma

    @gamma.setter
    def gamma(self, value: float) -> None:
        require_positive(gamma=value)
        self._gamma = value

    @property
    def anchor(self) -> Anchor | None:
        return self._anchor

    @property
    def odometry_span(self) -> tuple[float, float] | None:
        """(oldest, newest) stamp [s] of the odometry kept, None when there is none."""
        return (self._stamps[0], self._stamps[-1]) if self._stamps else None

    def reset(self) -> None:
        """Forget every odometry sample and the anchor."""
        self._stamps.clear()
        self._twists.clear()
        self._anchor = None

    def add_odometry(self, stamp: float, v: float, w: float) -> None:
        """
        Record a twist sample.

        Out-of-order samples are inserted in time order; a repeated stamp replaces the
        earlier sample.
        """
        require_finite(stamp=stamp, v=v, w=w)
        i = bisect.bisect_left(self._stamps, stamp)
        if i < len(self._stamps) and self._stamps[i] == stamp:
            self._twists[i] = (v, w)
        else:
            self._stamps.insert(i, stamp)
            self._twists.insert(i, (v, w))
        self._prune()

    def add_frame(self, stamp: float, rho: float, theta: float, kappa: float = 0.0) -> bool:
        """
        Re-anchor on a frame captured at ``stamp`` (kappa: the path's image curvature).

        A frame older than the current anchor is ignored (returns False): the newer frame
        already holds more information.
        """
        require_finite(stamp=stamp, rho=rho, theta=theta, kappa=kappa)
        if self._anchor is not None and stamp < self._anchor.stamp:
            return False
        self._anchor = Anchor(stamp, rho, theta, kappa)
        self._prune()
        return True

    def predict(self, stamp: float) -> tuple[float, float] | None:
        """(rho, theta) at ``stamp``, or None before the first frame."""
        predicted = self.predict_curved(stamp)
        return None if predicted is None else predicted[:2]

    def predict_curved(self, stamp: float) -> tuple[float, float, float] | None:
        """
        (rho, theta, kappa) at ``stamp``, or None before the first frame.

        The curvature is the anchor's (held constant along the arc).
        """
        require_finite(stamp=stamp)
        if self._anchor is None:
            return None
        rho, theta, kappa = self._anchor.rho, self._anchor.theta, self._anchor.kappa
        t = self._anchor.stamp
        if stamp < t:  # asked for the past: run the twist at the anchor backwards
            v, w = self._twist_at(t)
            return (*propagate(rho, theta, v, w, stamp - t, self._gamma, kappa), kappa)
        i = bisect.bisect_right(self._stamps, t)  # first sample after the anchor
        v, w = self._twist_at(t)
        while t < stamp:
            t_next = self._stamps[i] if i < len(self._stamps) else stamp
            t_next = min(t_next, stamp)
            rho, theta = propagate(rho, theta, v, w, t_next - t, self._gamma, kappa)
            t = t_next
            if i < len(self._stamps) and self._stamps[i] <= t:
                v, w = self._twists[i]
                i += 1
        return rho, theta, kappa

    def _twist_at(self, stamp: float) -> tuple[float, float]:
        """
        Twist at ``stamp`` by zero-order hold: the last sample at or before it.

        Before the first sample, the first one (the best guess available); no odometry:
        at rest.
        """
        if not self._stamps:
            return 0.0, 0.0
        i = bisect.bisect_right(self._stamps, stamp) - 1
        return self._twists[max(i, 0)]

    def _prune(self) -> None:
        if not self._stamps:
            return
        horizon = self._stamps[-1] - self.history
        if self._anchor is not None:
            horizon = min(horizon, self._anchor.stamp)
        # keep the last sample at or before the horizon: it holds the twist there
        k = bisect.bisect_right(self._stamps, horizon) - 1
        if k > 0:
            del self._stamps[:k]
            del self._twists[:k]
