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
Regulated speed: the paper's free v_d made a profile v_d(s, t) of what the camera sees.

ROS-free. One flag per heuristic, as Nav2's Regulated Pure Pursuit:

- ``regulate_curvature``: a lateral-acceleration limit, |v| <= sqrt(a_lat / |kappa|), with
  kappa the ground curvature of the tape (the curve features' kappa_im times the gamma
  estimate), and with a preview (the sharpest bend in view, kappa_b at distance d_b ahead)
  |v| <= sqrt(a_lat / |kappa_b| + 2 a_dec d_b): the bend's speed is reached at the bend;
- ``regulate_tape_end``: a visible tape end at arc length d ahead is a stop at it,
  |v| <= sqrt(2 a_dec max(d - end_margin, 0)) (the robot comes to rest AT the end); with
  no end in view, d is the visible length (an end can appear no nearer than that). The stop
  at the end latches: once d - end_margin <= 0 with the robot slower than END_LATCH_SPEED,
  v_d goes to zero and stays there (an end that leaves the view, range inf, or a line lost
  and seen again does not restart the robot) until :meth:`RegulatedSpeed.release` (the
  controller re-activated, its regulation reconfigured, or the clock restarted);
- ``regulate_confidence``: below ``confidence_full_speed`` the speed falls linearly to
  ``min_regulated_speed`` at the detector's confidence threshold.

The profile's own v_d (constant or ramp, reference.py) is the upper bound; the regulated
v_d follows a falling limit at once (rate-limited by ``2 regulation_decel``) and comes back
up jerk-limited (``regulation_jerk``, ``regulation_accel``). Its derivative is the exact
difference quotient of the values it takes, so v_d_dot fed to the laws integrates to v_d.
Derivation (the Lyapunov arguments with a time-varying v_d): docs/controller.md,
"Regulated speed".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .laws import Reference
from ..parameters import ParameterSet, ParamSpec, spec_defaults
from ..validation import require_finite

REGULATION_PARAMETERS: ParameterSet["RegulationSettings"] = ParameterSet((
    ParamSpec("regulate_curvature", False, "slow down for the curvature of the visible tape "
              "(lateral-acceleration limit max_lateral_accel); false = the paper's constant v_d"),
    ParamSpec("regulate_tape_end", False, "stop at the tape's visible end (tape_end, "
              "sensor_msgs/Range) instead of braking once the line is lost"),
    ParamSpec("regulate_confidence", False, "slow down while the detector's confidence is "
              "below confidence_full_speed"),
    ParamSpec("max_lateral_accel", 0.4, "lateral-acceleration limit v^2 |kappa| of the "
              "curvature regulation", "m/s^2", 1e-3, 20.0),
    ParamSpec("regulation_decel", 0.5, "deceleration of the regulated profile towards a "
              "curve and to the tape's end", "m/s^2", 1e-2, 20.0),
    ParamSpec("regulation_accel", 0.5, "largest acceleration of the regulated profile coming "
              "back up", "m/s^2", 1e-2, 20.0),
    ParamSpec("regulation_jerk", 2.0, "jerk limit of the regulated profile coming back up",
              "m/s^3", 1e-2, 100.0),
    ParamSpec("min_regulated_speed", 0.1, "floor of the curvature and confidence slow-downs "
              "(not of the stop at the end)", "m/s", 0.0, 5.0),
    ParamSpec("confidence_full_speed", 0.9, "confidence at and above which the confidence "
              "regulation allows full speed", "", 0.0, 1.0),
    ParamSpec("end_margin", 0.0, "stop this far before the tape's visible end", "m", 0.0, 5.0),
), lambda values: RegulationSettings(**values))


@dataclass(frozen=True)
@spec_defaults(REGULATION_PARAMETERS)
class RegulationSettings:
    """The regulated speed's flags and limits: REGULATION_PARAMETERS."""

    regulate_curvature: bool
    regulate_tape_end: bool
    regulate_confidence: bool
    max_lateral_accel: float
    regulation_decel: float
    regulation_accel: float
    regulation_jerk: float
    min_regulated_speed: float
    confidence_full_speed: float
    end_margin: float

    def __post_init__(self) -> None:
        REGULATION_PARAMETERS.check_fields(self)

    @property
    def enabled(self) -> bool:
        """Tell whether any heuristic is on (off: the profile's v_d bit for bit)."""
        return self.regulate_curvature or self.regulate_tape_end or self.regulate_confidence


# --- the limits, each a free function -----------------------------------------------------

def curvature_speed_limit(kappa: float, max_lateral_accel: float) -> float:
    """Return sqrt(a_lat / |kappa|) [m/s] (inf on a straight line, or NaN curvature)."""
    if not math.isfinite(kappa) or kappa == 0.0:
        return math.inf
    return math.sqrt(max_lateral_accel / abs(kappa))


def braking_speed_limit(distance: float, decel: float, v_there: float = 0.0) -> float:
    """
    Return the speed [m/s] from which ``decel`` reaches ``v_there`` within ``distance`` [m].

    sqrt(v_there^2 + 2 decel max(distance, 0)); inf for an infinite distance.
    """
    if math.isinf(distance) or math.isnan(distance):
        return math.inf
    return math.sqrt(v_there * v_there + 2.0 * decel * max(distance, 0.0))


def confidence_speed_limit(confidence: float, v_max: float, v_min: float, threshold: float,
                           full: float) -> float:
    """
    Return the speed allowed at ``confidence``: v_max from ``full`` on, v_min at ``threshold``.

    Linear in between; v_max when full <= threshold, or for a NaN confidence (no frame).
    """
    if not math.isfinite(confidence) or full <= threshold or confidence >= full:
        return v_max
    share = min(max((confidence - threshold) / (full - threshold), 0.0), 1.0)
    return min(v_max, v_min + share * (v_max - v_min))


def allowed_speed(v_max: float, settings: RegulationSettings, *, kappa: float = 0.0,
                  preview: tuple[float, float] | None = None,
                  visible_length: float = math.inf, end_distance: float = math.inf,
                  confidence: float = math.nan, confidence_threshold: float = 0.0) -> float:
    """
    Return the speed [m/s, >= 0] every enabled heuristic allows now, at most ``v_max``.

    kappa [1/m]: ground curvature of the tape at the robot; preview: (kappa [1/m], distance
    [m]) of a bend in view ahead, whose speed must be reached within that distance (None:
    no preview); visible_length [m]: how far ahead the camera sees the tape; end_distance
    [m]: arc length to the tape's visible end (inf: none in view).
    """
    v_max = abs(v_max)
    limit = v_max
    floor = min(settings.min_regulated_speed, v_max)
    if settings.regulate_curvature:
        limit = min(limit, max(curvature_speed_limit(kappa, settings.max_lateral_accel), floor))
        if preview is not None:
            v_bend = max(curvature_speed_limit(preview[0], settings.max_lateral_accel), floor)
            limit = min(limit, braking_speed_limit(preview[1], settings.regulation_decel,
                                                   v_bend))
    if settings.regulate_confidence:
        limit = min(limit, confidence_speed_limit(confidence, v_max, floor,
                                                  confidence_threshold,
                                                  settings.confidence_full_speed))
    if settings.regulate_tape_end:
        # an end out of view is at least the visible length away: never faster than a stop
        # within what the camera sees
        distance = end_distance if math.isfinite(end_distance) else visible_length
        limit = min(limit, braking_speed_limit(distance - settings.end_margin,
                                               settings.regulation_decel))
    return limit


# the bend preview: curvature is dyaw/ds over this much arc [m] (four widths of a 5 cm tape:
# what a circle fit of the features resolves, centreline.MIN_BEND_SPAN_WIDTHS), at most
# PREVIEW_MAX_TURN over it (a sharper turn is the tape folding, or noise)
PREVIEW_WINDOW = 0.2
PREVIEW_MAX_TURN = 0.5 * math.pi
PREVIEW_STEP = 0.02  # [m] the path is read every this much arc
# below this |kappa| [1/m] (radius 50 m) a bend limits no speed this robot reaches: none
PREVIEW_MIN_KAPPA = 0.02


def bend_preview(path_xyyaw: np.ndarray, settings: RegulationSettings,
                 window: float = PREVIEW_WINDOW) -> tuple[float, float] | None:
    """
    Return the bend in view that limits the speed most: (kappa [1/m], distance ahead [m]).

    ``path_xyyaw``: (N, 3) poses x, y [m], yaw [rad] along the tape from the reference point
    (``/tape_path``). The curvature of the window of arc [d, d + w] is its turn over w,
    bounded by PREVIEW_MAX_TURN / w; its distance is its start d (where such a bend begins
    at the latest). The bend chosen minimises the speed :func:`allowed_speed` allows for it
    now, sqrt(v_bend^2 + 2 a_dec d). None: no bend (a straight, fewer than two poses, or a
    path shorter than the window).
    """
    path = np.asarray(path_xyyaw, dtype=float).reshape(-1, 3)
    path = path[np.all(np.isfinite(path), axis=1)]
    if len(path) < 2:
        return None
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(path[:, :2], axis=0).T))))
    keep = np.concatenate(([True], np.diff(s) > 0.0))
    s, yaw = s[keep], np.unwrap(path[keep, 2])
    if len(s) < 2 or s[-1] < window:
        return None
    start = np.append(np.arange(0.0, s[-1] - window, min(PREVIEW_STEP, window / 4.0)),
                      s[-1] - window)
    turn = np.interp(start + window, s, yaw) - np.interp(start, s, yaw)
    kappa = np.clip(turn, -PREVIEW_MAX_TURN, PREVIEW_MAX_TURN) / window
    bends = np.abs(kappa) >= PREVIEW_MIN_KAPPA
    if not np.any(bends):
        return None
    lateral, floor = settings.max_lateral_accel, settings.min_regulated_speed
    v_bend = np.maximum(np.sqrt(lateral / np.maximum(np.abs(kappa), 1e-12)), floor)
    need = np.where(bends, v_bend * v_bend + 2.0 * settings.regulation_decel * start, np.inf)
    i = int(np.argmin(need))
    return float(abs(kappa[i])), float(start[i])


# [m/s] the robot is AT the tape's end once the end is within end_margin (at the speed
# loop's lag) and it moves slower than this: the last creep, not the braking from speed
# (latched earlier, a fast robot would stop short of the end)
END_LATCH_SPEED = 0.02


def tape_end_reached(settings: RegulationSettings, end_distance: float, speed: float) -> bool:
    """Tell whether the robot, at ``speed`` [m/s], reached the tape's end (the stop latches)."""
    return (settings.regulate_tape_end and math.isfinite(end_distance)
            and end_distance - settings.end_margin <= 0.0 and abs(speed) < END_LATCH_SPEED)


# --- the profile -----------------------------------------------------------------------

class RegulatedSpeed:
    """
    v_d following the allowed speed: down at once (rate-limited), up jerk-limited.

    The state: the current |v_d|, its rate, and the latched stop at the tape's end.
    :meth:`restart` after every stop (keeps the latch); :meth:`release` clears the latch.
    """

    def __init__(self, settings: RegulationSettings) -> None:
        self.settings = settings
        self._speed: float | None = None   # |v_d| [m/s]
        self._rate = 0.0                   # d|v_d|/dt of the rise [m/s^2]
        self._on_profile = False           # the last output was the profile's own
        self._at_end = False               # the tape's end was reached: v_d stays zero

    def restart(self) -> None:
        """Start again from the profile's own v_d at the next step (a reached end stays)."""
        self._speed, self._rate, self._on_profile = None, 0.0, False

    def release(self) -> None:
        """Forget a reached tape end (the operator's new start), then :meth:`restart`."""
        self._at_end = False
        self.restart()

    @property
    def speed(self) -> float | None:
        return self._speed

    @property
    def stopped_at_end(self) -> bool:
        """Tell whether the stop at the tape's end is latched (v_d zero until release)."""
        return self._at_end

    def step(self, profile: Reference, allowed: float, dt: float,
             end_reached: bool = False) -> Reference:
        """
        Return the regulated reference for this period: profile's v_d capped by ``allowed``.

        ``allowed`` >= 0 from :func:`allowed_speed`; dt [s] > 0 the period. The sign of the
        profile's v_d is kept (backwards travel regulates |v_d|). While nothing limits it,
        the profile's own reference is returned as it is. ``end_reached``
        (:func:`tape_end_reached`) latches the stop: from then on the cap is zero.
        """
        require_finite(dt=dt)
        self._at_end = self._at_end or end_reached
        if self._at_end:
            allowed = 0.0
        v_profile = abs(profile.v_d)
        before = self._speed
        if allowed >= v_profile and (before is None or self._on_profile):
            self._speed, self._rate, self._on_profile = v_profile, 0.0, True
            return profile
        cap = min(v_profile, max(allowed, 0.0))
        if before is None:
            before = cap
        s = self.settings
        if cap < before:  # a falling limit: follow it, at most 2 regulation_decel
            after = max(cap, before - 2.0 * s.regulation_decel * dt)
            self._rate = 0.0
        else:             # coming back up: jerk- and acceleration-limited, no overshoot
            gap = cap - before
            rate = min(self._rate + s.regulation_jerk * dt, s.regulation_accel,
                       math.sqrt(2.0 * s.regulation_jerk * gap))
            after = min(before + rate * dt, cap)
            self._rate = rate if after < cap else 0.0
        self._speed = after
        self._on_profile = after >= v_profile
        sign = -1.0 if profile.v_d < 0.0 else 1.0
        return Reference(sign * after, sign * (after - before) / dt)
