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
The controller's supervisor around the law, ROS-free.

Input gating, the data-age watchdog, the controlled stop, the speed-profile restart, the
clock watchdog and the time-jump reset. The controller node feeds it plain floats (stamps and
now in seconds of the node's clock, wall times in seconds of a steady clock) and publishes
what :meth:`ControllerSupervisor.step` (one control period) or
:meth:`ControllerSupervisor.watchdog` (the node's clock stands still) returns:

- odometry and line features are checked before use: non-finite values, confidences
  outside [0, 1], |rho| above ``rho_limit``, stamps more than ``future_stamp_tolerance``
  after now and stamps older than the last accepted one are ignored (the reason is
  returned for a rate-limited warning); odometry in unexpected frames is reported once;
- a frame whose confidence is below ``confidence_threshold`` (or 0, or NaN) means "no
  line": adaptation freezes at once and the law goes on with the prediction from the last
  valid frame until that frame is ``feature_timeout`` old;
- with the newest valid frame older than ``feature_timeout`` (line lost, detector silent)
  and fresh odometry: a controlled stop (``stop_mode`` brake): a torque-mode velocity loop
  on the odometry brings the robot to rest along a ramp of ``stop_decel`` and then holds
  it there (optionally turning towards the side where the line was last seen,
  ``search_turn_rate``; or, when the first frames show no line, turning left,
  ``start_search_turn_rate``: a forward camera started with the tape out of view);
- zero torque (and a zero velocity command in the kinematic modes) while the newest
  odometry is older than ``odometry_timeout``, with ``stop_mode`` zero_torque, when the law
  fails on bad numbers, and while the node's clock stands still (:meth:`watchdog`);
  entering and leaving each state is reported once;
- the law integrates its estimates over the measured interval between control periods,
  bounded to ``MAX_STEP_RATIO`` periods; an interval within ``STEP_SNAP`` of
  ``control_period`` integrates with ``control_period`` itself (lockstep: bit-identical);
- the speed profile restarts from the measured speed after every stop and after a
  change of the profile;
- time going backwards (a restarted simulator) drops the buffered odometry and frames;
- inputs stamped on another clock than the node's (``use_sim_time`` not that of their
  publishers: timebase.py) are reported once, and :attr:`time_base_problem` says so.

The supervisor composes the input gate (gate.py), the data-age and clock watchdogs
(watchdogs.py) and the mode machine with its transition table (modes.py); the braking law
is ``laws.braking_law``.

Docs: docs/controller.md ("Safety and bad input", "Reliability").
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .controller import (CONTROLLER_PARAMETERS, STATE_FIELDS, ControllerConfig, Mode,
                         PathFollowingController, zero_output_state)
from .gate import InputGate
from .laws import Reference, search_turn_rate
from .modes import TRANSITIONS, ModeEvent, ModeMachine, SupervisorMode
from ..parameters import ParameterSet, ParamSpec, merge_sets, pick, spec_defaults
from .predictor import FeaturePredictor
from .reference import PROFILE_PARAMETERS, ProfileKind, SpeedProfile
from .robot import saturate_torques
from .speed_regulation import (REGULATION_PARAMETERS, RegulatedSpeed, RegulationSettings,
                               allowed_speed, bend_preview, tape_end_reached)
from .stopping import StopSpeedLoop
from .timebase import TimeBaseCheck
from .watchdogs import ClockWatchdog, FeatureWatchdog, OdometryWatchdog

# appended to controller.STATE_FIELDS in the published state (flags are 0/1)
FLAG_FIELDS = ("active", "line_lost", "stale_odometry", "stale_features", "bad_value",
               "braking", "searching", "clock_lost")
EXTRA_FIELDS = ("frame_stamp", "frame_age", "odometry_age", "v_d_dot", "dt", "kappa")
FEATURE_INPUTS = ("line", "curve")  # line_features (PointStamped) or curve_features
STATE_NAMES = (*STATE_FIELDS, *FLAG_FIELDS, *EXTRA_FIELDS)  # labels of StepResult.state

STOP_MODES = ("brake", "zero_torque")
# an interval this close to control_period [s] is the period itself (lockstep sim time
# gives k T - (k - 1) T, which differs from T in the last bits)
STEP_SNAP = 1e-6
MAX_STEP_RATIO = 2.0   # the law never integrates over more than this many periods
LATE_RATIO = 1.5       # an interval above this many periods is a late tick (reported)


SUPERVISOR_PARAMETERS: ParameterSet[SupervisorSettings] = ParameterSet((
    ParamSpec("feature_timeout", 0.5, "controlled stop when the newest valid frame is older "
              "than this", "s", 1e-3, 60.0),
    ParamSpec("odometry_timeout", 0.1, "zero torque when the newest odometry is older than this",
              "s", 1e-3, 60.0),
    ParamSpec("control_period", 0.01, "T_control of the torque timer (the paper: 0.01); below "
              "2 ms a Python node cannot keep its period", "s", 2e-3, 1.0),
    ParamSpec("confidence_threshold", 0.5, "frames with confidence below this count as no line",
              "", 0.0, 1.0),
    ParamSpec("future_stamp_tolerance", 0.05, "reject messages stamped more than this after now "
              "(lockstep sensors stamped t arrive before /clock = t)", "s", 0.0, 10.0),
    ParamSpec("odometry_history", 2.0, "odometry kept for replaying late frames", "s", 0.05,
              60.0),
    ParamSpec("feature_input", "line", "line: rho, theta from line_features (straight line); "
              "curve: rho, theta and curvature from curve_features", choices=FEATURE_INPUTS,
              read_only=True),
    ParamSpec("rho_limit", 20.0, "frames with a larger |rho| are implausible and ignored (a "
              "camera with a 174 deg field of view sees |rho| up to 20)", "", 0.1, 1e3),
    ParamSpec("stop_mode", "brake", "on lost line / stale features with fresh odometry: brake "
              "to rest and hold (velocity loop on the odometry), or zero_torque (coast)",
              choices=STOP_MODES),
    ParamSpec("stop_decel", 1.0, "deceleration of the braking ramp", "m/s^2", 0.05, 20.0),
    ParamSpec("stop_gain", 4.0, "gain of the stop's velocity loop (speed and turn rate)", "1/s",
              0.1, 100.0),
    ParamSpec("search_turn_rate", 0.0, "while stopped after losing the line: turn at this rate "
              "towards the side where it was last seen, for one full turn (0: off)", "rad/s",
              0.0, 5.0),
    ParamSpec("start_search_turn_rate", 0.0, "while stopped at the start with frames that show "
              "no line (none valid yet): turn left at this rate for one full turn, so that a "
              "forward camera sweeps the floor around the robot (0: off)", "rad/s", 0.0, 5.0),
    ParamSpec("clock_timeout", 1.0, "wall time without /clock (or ticks) after which zero "
              "torque is published on the wall clock every control_period", "s", 0.05, 60.0),
    ParamSpec("odometry_frame", "odom", "expected header.frame_id of /odom (warned once "
              "otherwise)"),
    ParamSpec("base_frame", "base_link", "expected child_frame_id of /odom (the twist's frame; "
              "warned once otherwise) and frame_id of /cmd_vel"),
), lambda values: SupervisorSettings(**values))


@dataclass(frozen=True)
@spec_defaults(SUPERVISOR_PARAMETERS)
class SupervisorSettings:
    """Data-age, input and stop rules (not part of the control law): SUPERVISOR_PARAMETERS."""

    feature_timeout: float
    odometry_timeout: float
    control_period: float
    confidence_threshold: float
    future_stamp_tolerance: float
    odometry_history: float
    feature_input: str
    rho_limit: float
    stop_mode: str
    stop_decel: float
    stop_gain: float
    search_turn_rate: float
    start_search_turn_rate: float
    clock_timeout: float
    odometry_frame: str
    base_frame: str

    def __post_init__(self) -> None:
        SUPERVISOR_PARAMETERS.check_fields(self)

    @property
    def search_duration(self) -> float:
        """How long [s] a search turns: one full turn at ``search_turn_rate`` (0: none)."""
        return 2.0 * math.pi / self.search_turn_rate if self.search_turn_rate > 0.0 else 0.0


@dataclass(frozen=True)
class SupervisorConfig:
    """The controller node's whole configuration."""

    controller: ControllerConfig = ControllerConfig()
    profile: SpeedProfile = SpeedProfile()
    settings: SupervisorSettings = SupervisorSettings()
    regulation: RegulationSettings = RegulationSettings()


def build_supervisor_config(values: Mapping[str, Any]) -> SupervisorConfig:
    """Build the SupervisorConfig from the values of :data:`PARAMETERS`."""
    return SupervisorConfig(
        CONTROLLER_PARAMETERS.builder(pick(values, CONTROLLER_PARAMETERS.names)),
        PROFILE_PARAMETERS.builder(pick(values, PROFILE_PARAMETERS.names)),
        SUPERVISOR_PARAMETERS.builder(pick(values, SUPERVISOR_PARAMETERS.names)),
        REGULATION_PARAMETERS.builder(pick(values, REGULATION_PARAMETERS.names)))


# every parameter of the controller node (docs/controller.md's table is generated from it)
PARAMETERS: ParameterSet[SupervisorConfig] = merge_sets(
    CONTROLLER_PARAMETERS, PROFILE_PARAMETERS, SUPERVISOR_PARAMETERS, REGULATION_PARAMETERS,
    builder=build_supervisor_config)


@dataclass(frozen=True)
class Notice:
    """
    A line for the log.

    A warning (``throttled``: one that can repeat every period) or, with ``warning``
    False, an info line.
    """

    text: str
    warning: bool = True
    throttled: bool = False


@dataclass(frozen=True)
class StepResult:
    """What one control period publishes, and what to log."""

    torques: tuple[float, float]         # (tau_left, tau_right) [N m], always finite
    cmd: tuple[float, float] | None      # (v, w) command in the kinematic modes
    state: dict[str, float]              # STATE_FIELDS + FLAG_FIELDS + EXTRA_FIELDS
    unsafe_reason: str | None            # why the law is not running (None: data fresh)
    notices: tuple[Notice, ...] = ()


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _preview_of(stamp: float, bend: tuple[float, float] | None) -> tuple[float, float, float]:
    """Return the preview (stamp, kappa, distance) of ``bend_preview``'s answer; kappa 0: none."""
    return (stamp, 0.0, math.inf) if bend is None else (stamp, *bend)


class ControllerSupervisor:
    """
    The law, the feature predictor and the speed profile behind the safety rules.

    Composed of the input gate (gate.py), the watchdogs (watchdogs.py) and the mode machine
    (modes.py); the braking law is ``laws.braking_law``. ``transitions``: the mode table
    (``modes.TRANSITIONS``; a test passes an incomplete one).
    """

    def __init__(self, config: SupervisorConfig, *,
                 transitions: Mapping[tuple[SupervisorMode, ModeEvent], SupervisorMode]
                 = TRANSITIONS) -> None:
        self._config = config
        settings = config.settings
        self._controller = PathFollowingController(config.controller)
        self._predictor = FeaturePredictor(self._controller.estimates.gamma,
                                           history=settings.odometry_history)
        self._gate = InputGate(settings)
        self._odometry_watch = OdometryWatchdog(settings.odometry_timeout)
        self._feature_watch = FeatureWatchdog(settings.feature_timeout)
        self._clock_watch = ClockWatchdog(settings.clock_timeout)  # wall s of a steady clock
        self._modes = ModeMachine(transitions)
        self._last_tick: float | None = None
        self._latest_now: float | None = None    # newest 'now' seen by any call
        self._unsafe_reason: str | None = None
        self._pending: list[Notice] = []          # notices of the input calls, for step()
        self._time_base = TimeBaseCheck()         # inputs stamped on another clock
        self._regulated = RegulatedSpeed(config.regulation)
        self._stop_loop = StopSpeedLoop()
        self._reset_data()

    def _reset_data(self) -> None:
        self._predictor.reset()
        self._gate.reset()
        self._twist = (0.0, 0.0)
        self._line_lost = False
        self._last_rho: float | None = None      # centred rho of the newest valid frame
        self._profile_start: tuple[float, float] | None = None  # (time, speed) of (re)start
        self._stop_start: tuple[float, float, float] | None = None  # (time, v, w) of a stop
        self._confidence = math.nan               # of the newest valid frame
        self._preview: tuple[float, float, float] | None = None  # (stamp, kappa, distance)
        # the newest tape_path's (stamp, poses, regulation settings), its preview not computed
        # yet: only the curvature regulation reads it (_current_preview)
        self._preview_path: tuple[float, np.ndarray, RegulationSettings] | None = None
        self._tape_end: tuple[float, float, float] | None = None  # (stamp, range, visible)
        self._regulated.release()
        self._stop_loop.reset()

    def release_tape_end(self) -> None:
        """Let a robot stopped at the tape's end go again (the node's activate)."""
        self._regulated.release()

    # --- read-only views -----------------------------------------------------------------
    @property
    def config(self) -> SupervisorConfig:
        return self._config

    @property
    def settings(self) -> SupervisorSettings:
        return self._config.settings

    @property
    def profile(self) -> SpeedProfile:
        return self._config.profile

    @property
    def controller(self) -> PathFollowingController:
        return self._controller

    @property
    def predictor(self) -> FeaturePredictor:
        return self._predictor

    @property
    def odometry_stamp(self) -> float | None:
        """Stamp [s] of the newest accepted odometry."""
        return self._gate.odometry_stamp

    @property
    def twist(self) -> tuple[float, float]:
        """(v, w) of the newest accepted odometry ((0, 0) before any)."""
        return self._twist

    @property
    def frame_stamp(self) -> float | None:
        """Stamp [s] of the newest accepted frame, valid or no-line."""
        return self._gate.frame_stamp

    @property
    def line_lost(self) -> bool:
        return self._line_lost

    @property
    def preview(self) -> tuple[float, float, float] | None:
        """Return the bend preview, (stamp [s], kappa [1/m], distance [m]); kappa 0: none."""
        return self._current_preview()

    @property
    def unsafe_reason(self) -> str | None:
        """Why the last period did not run the law (None: it did, or no period yet)."""
        return self._unsafe_reason

    @property
    def mode(self) -> SupervisorMode:
        """Return what the last period did: control, brake (controlled stop), zero or start."""
        return self._modes.mode

    @property
    def clock_lost(self) -> bool:
        """Tell whether :meth:`watchdog` publishes in place of the control periods."""
        return self._clock_watch.lost

    @property
    def time_base_problem(self) -> str | None:
        """Return why the inputs' stamps are on another clock than the node's (None: same)."""
        return self._time_base.problem

    @property
    def is_kinematic(self) -> bool:
        return self._controller.config.mode in (Mode.KINEMATIC, Mode.KINEMATIC_ADAPTIVE)

    # --- configuration -------------------------------------------------------------------
    def reconfigure(self, config: SupervisorConfig) -> bool:
        """
        Apply a new configuration from the next period; True if the law's changed.

        Estimates are kept unless the nominal model changed; a new profile restarts.
        """
        old = self._controller.config
        self._controller.reconfigure(config.controller)
        if config.profile != self._config.profile:
            self._profile_start = None  # restart the profile from the current speed
        settings = config.settings
        if settings.odometry_history != self._config.settings.odometry_history:
            self._predictor.history = settings.odometry_history
        self._gate.settings = settings
        self._odometry_watch.timeout = settings.odometry_timeout
        self._feature_watch.timeout = settings.feature_timeout
        self._clock_watch.timeout = settings.clock_timeout
        if config.regulation != self._config.regulation:
            self._regulated.settings = config.regulation
            self._regulated.release()
        self._config = config
        return config.controller != old

    # --- time ----------------------------------------------------------------------------
    def _observe(self, now: float) -> None:
        """Note the node's clock; a clock that went backwards drops the buffered data."""
        if self._latest_now is not None and now < self._latest_now:
            self._pending.append(Notice(
                f"clock jumped backwards ({self._latest_now:.3f} -> {now:.3f} s; simulator "
                "restarted?): dropping buffered odometry and frames"))
            self._reset_data()
            self._last_tick = None
        self._latest_now = now

    def _check_time_base(self, what: str, stamp: float, now: float) -> None:
        began = self._time_base.check(what, stamp, now)
        if began is not None:
            self._pending.append(Notice(began))

    # --- inputs --------------------------------------------------------------------------
    def check_odometry_frames(self, frame_id: str, child_frame_id: str) -> str | None:
        """Warn the first time odometry comes in frames other than the expected ones."""
        return self._gate.check_odometry_frames(frame_id, child_frame_id)

    def on_odometry(self, stamp: float, v: float, w: float, now: float) -> str | None:
        """
        Take the twist (v [m/s], w [rad/s]) measured at ``stamp``.

        Returns None if accepted, else why it was ignored.
        """
        self._observe(now)
        self._check_time_base("odometry", stamp, now)
        rejected = self._gate.admit_odometry(stamp, v, w, now)
        if rejected is not None:
            return rejected
        self._predictor.add_odometry(stamp, v, w)
        self._stop_loop.add_odometry(stamp, v)
        self._twist = (v, w)
        return None

    def on_features(self, stamp: float, rho_c: float, theta_c: float, confidence: float,
                    now: float, kappa: float = 0.0,
                    preview: tuple[float, float] | None = None) -> str | None:
        """
        Take the physical camera's features of the frame captured at ``stamp``.

        kappa: the path's image-plane curvature at the nearest point (0: a straight line);
        preview: (ground curvature [1/m], arc length ahead [m]) of the sharpest bend in
        view, for the regulated speed (None: none known).

        Returns None if accepted (a no-line frame is accepted: it marks the line lost),
        else why it was ignored.
        """
        self._observe(now)
        self._check_time_base("line features", stamp, now)
        verdict = self._gate.admit_frame(stamp, rho_c, theta_c, confidence, now, kappa)
        if verdict.rejected is not None:
            return verdict.rejected
        if verdict.no_line:
            # not a valid feature: the law goes on with the prediction from the last valid
            # frame (adaptation frozen) until that is feature_timeout old, then the stop
            self._line_lost = True
            return None
        try:
            rho0, theta0 = self._controller.centred_features(rho_c, theta_c, kappa)
            self._predictor.gamma = self._controller.estimates.gamma
            self._predictor.add_frame(stamp, rho0, theta0, kappa)
        except (ValueError, ArithmeticError) as err:
            return f"line features rejected: {err}"
        self._line_lost = False
        self._last_rho = rho0
        self._confidence = confidence
        if preview is not None:
            self._preview, self._preview_path = (stamp, *preview), None
        return None

    def on_tape_path(self, stamp: float, points: Any, now: float) -> str | None:
        """
        Take the tape in view (``/tape_path``): (N, 3) x, y [m], yaw [rad] in ``base_link``.

        From the reference point on, as the detector saw it at ``stamp``; its sharpest bend
        (``speed_regulation.bend_preview``) is the curvature regulation's preview until
        ``feature_timeout`` old; no poses: no bend known. Returns None if accepted, else why
        it was ignored.
        """
        self._observe(now)
        if not math.isfinite(stamp):
            return f"tape path ignored: stamp {stamp}"
        last = self._preview_path or self._preview
        if last is not None and stamp < last[0]:
            return f"tape path ignored: stamp {stamp:.3f} s older than the last one"
        regulation = self._config.regulation
        try:
            if not regulation.regulate_curvature:  # the preview is computed once it is read
                self._preview_path = (stamp, np.array(points, dtype=float).reshape(-1, 3),
                                      regulation)
                return None
            bend = bend_preview(points, regulation)
        except ValueError as err:
            return f"tape path ignored: {err}"
        self._preview, self._preview_path = _preview_of(stamp, bend), None
        return None

    def _current_preview(self) -> tuple[float, float, float] | None:
        """Return the bend preview, computing that of a tape path not read before."""
        if self._preview_path is not None:
            stamp, points, regulation = self._preview_path
            self._preview, self._preview_path = (_preview_of(stamp, bend_preview(points,
                                                                                 regulation)),
                                                 None)
        return self._preview

    def on_tape_end(self, stamp: float, distance: float, visible: float,
                    now: float) -> str | None:
        """
        Take the tape's visible end: arc length ``distance`` [m] ahead (inf: out of view).

        ``visible`` [m]: how far ahead the camera sees the tape (the Range's max_range).
        Returns None if accepted, else why it was ignored.
        """
        self._observe(now)
        if math.isfinite(stamp) and math.isnan(distance) and visible == 0.0:
            return None  # the detector's "no tape in this frame": nothing to learn, no fault
        if not (math.isfinite(stamp) and not math.isnan(distance) and distance >= 0.0
                and math.isfinite(visible) and visible >= 0.0):
            return (f"tape end ignored: range {distance}, max_range {visible} and stamp {stamp} "
                    "must be >= 0 (range inf: no end in view)")
        if self._tape_end is not None and stamp < self._tape_end[0]:
            return f"tape end ignored: stamp {stamp:.3f} s older than the last one"
        self._tape_end = (stamp, distance, visible)
        return None

    def _regulate(self, ref: Reference, kappa: float, now: float, dt: float) -> Reference:
        """Return the profile's reference capped by the regulated speed (speed_regulation.py)."""
        if not self._config.regulation.enabled:
            return ref
        end, visible, preview = math.inf, math.inf, None
        v = abs(self._twist[0])
        if self._tape_end is not None:
            stamp, end, visible = self._tape_end
            # travelled since the stamp, and what the speed loop's lag adds after v_d = 0
            end -= v * max(now - stamp, 0.0) + v / self._controller.config.gains.k_v
        latest = self._current_preview()
        if latest is not None and now - latest[0] <= self.settings.feature_timeout:
            stamp, bend, distance = latest
            preview = (bend, distance - v * max(now - stamp, 0.0))
        allowed = allowed_speed(
            ref.v_d, self._config.regulation, kappa=kappa * self._controller.estimates.gamma,
            preview=preview, visible_length=visible, end_distance=end,
            confidence=self._confidence, confidence_threshold=self.settings.confidence_threshold)
        return self._regulated.step(ref, allowed, dt if dt > 0.0 else self.settings.control_period,
                                    tape_end_reached(self._config.regulation, end, v))

    # --- the clock watchdog --------------------------------------------------------------
    def on_clock(self, wall: float) -> None:
        """Note a message of the node's clock source (/clock) arriving at ``wall`` [s, steady]."""
        self._clock_watch.alive(wall)

    def watchdog(self, wall: float) -> StepResult | None:
        """
        Check every control period of a steady clock; return a result to publish, or None.

        When neither a control period nor a clock message came for ``clock_timeout`` of
        wall time, on two calls in a row (one stall of the whole process is not enough),
        it returns zero torque and the first such result says so; without a clock the
        data ages cannot be judged, so the odometry counts as stale.
        """
        standstill = self._clock_watch.check(wall)
        if standstill is None:
            return None
        notices = []
        if standstill.first:
            self._modes.fire(ModeEvent.CLOCK_LOST)
            self._unsafe_reason = "the node's clock stands still"
            notices.append(Notice(
                f"the node's clock has not advanced for {standstill.silent:.2f} s of wall time "
                "(no /clock: with use_sim_time true, is the simulator running?): publishing "
                f"zero torque every {self.settings.control_period} s on the wall clock until "
                "it runs again"))
        self._profile_start = None
        self._stop_start = None
        now = self._latest_now if self._latest_now is not None else 0.0
        torques, cmd, state = self._zero(now)
        return StepResult(torques, cmd, state, self._unsafe_reason, tuple(notices))

    # --- the control period --------------------------------------------------------------
    def step(self, now: float, wall: float | None = None) -> StepResult:
        """
        One control period at ``now`` [s]: always a result, the law or a safe command.

        ``wall`` [s, steady clock] feeds the clock watchdog.
        """
        if wall is not None:
            self._clock_watch.alive(wall)
        self._observe(now)
        notices, self._pending = self._pending, []
        if self._clock_watch.resume():
            notices.append(Notice(f"the node's clock runs again (t = {now:.3f} s)",
                                  warning=False))
        try:
            torques, cmd, state = self._compute(now, notices)
        except (ValueError, ArithmeticError) as err:  # bad numbers: e.g. overflow in a law
            notices.append(Notice(f"control step failed, holding zero torque: {err}",
                                  throttled=True))
            torques, cmd, state = self._zero(now, bad_value=True)
        if not _finite(*torques):  # never reached with the core's checks
            torques = (0.0, 0.0)
        return StepResult(torques, cmd, state, self._unsafe_reason, tuple(notices))

    def _interval(self, now: float, notices: list[Notice]) -> float:
        """Return the integration step: the measured interval, bounded (see module docstring)."""
        period = self.settings.control_period
        last, self._last_tick = self._last_tick, now
        if last is None:
            return period
        dt = now - last
        if abs(dt - period) <= STEP_SNAP:
            return period
        if dt > LATE_RATIO * period and self.mode is SupervisorMode.CONTROL:
            notices.append(Notice(f"control period late: {dt:.4f} s since the last one "
                                  f"(control_period {period} s); integrating over "
                                  f"{min(dt, MAX_STEP_RATIO * period):.4f} s", throttled=True))
        if dt > self.settings.clock_timeout:
            notices.append(Notice(f"clock jumped forward by {dt:.3f} s"))
        return min(dt, MAX_STEP_RATIO * period)

    def _compute(self, now: float, notices: list[Notice]):
        dt = self._interval(now, notices)
        odom_reason, feature_reason = self._unsafe(now)
        reason = ", ".join(r for r in (odom_reason, feature_reason) if r) or None
        if reason is None:
            event = ModeEvent.DATA_FRESH
        elif odom_reason is None and self.settings.stop_mode == "brake":
            event = ModeEvent.FEATURES_STALE
        else:
            event = ModeEvent.UNSAFE
        if self._modes.fire(event):
            notices.append(self._entered(reason))
        mode, self._unsafe_reason = self.mode, reason
        if mode is not SupervisorMode.BRAKE:
            self._stop_start = None
        if mode is not SupervisorMode.CONTROL:
            self._profile_start = None
            self._regulated.restart()
        if mode is SupervisorMode.ZERO:
            return self._zero(now, dt=dt)
        if mode is SupervisorMode.BRAKE:
            return self._brake(now, dt)
        predicted = self._predictor.predict_curved(now)
        assert predicted is not None  # _unsafe() checked the anchor
        rho, theta, kappa = predicted
        v, w = self._twist
        if self._profile_start is None:
            self._profile_start = (now, v)
        t0, v0 = self._profile_start
        ref = self._regulate(self.profile.reference(max(now - t0, 0.0), v0), kappa, now, dt)
        if dt > 0.0:
            out = self._controller.step(rho, theta, v, w, ref, dt=dt, adapt=not self._line_lost,
                                        kappa=kappa)
        else:  # a second period at the same time: nothing to integrate over
            out = self._controller.step(rho, theta, v, w, ref, dt=1.0, adapt=False, kappa=kappa)
        # keep the predictor's gamma on the estimate the law just used
        self._predictor.gamma = self._controller.estimates.gamma
        state = dict(out.state)
        state.update(self._flags(now, active=True), v_d_dot=ref.v_d_dot, dt=dt, kappa=kappa)
        cmd = (ref.v_d, out.w_cmd) if self.is_kinematic else None
        return (out.tau_left, out.tau_right), cmd, state

    def _entered(self, reason: str | None) -> Notice:
        """Return the log line for entering the current mode (``reason``: why not control)."""
        mode = self.mode
        if mode is SupervisorMode.ZERO:
            return Notice(f"holding zero torque, adaptation frozen: {reason}")
        if mode is SupervisorMode.BRAKE:
            return Notice(f"braking to rest at {self.settings.stop_decel} m/s^2 and holding, "
                          f"adaptation frozen: {reason}")
        return Notice("valid features and odometry: controlling", warning=False)

    def _brake(self, now: float, dt: float):
        """Brake to a controlled stop: velocity loop to rest along a stop_decel ramp, then hold."""
        settings, law = self.settings, self._controller.config
        v, w = self._twist
        if self._stop_start is None:
            self._stop_start = (now, v, w)
            self._stop_loop.reset()
        t0, v0, _ = self._stop_start
        elapsed = max(now - t0, 0.0)
        ramp = SpeedProfile(0.0, ProfileKind.RAMP, settings.stop_decel).reference(elapsed, v0)
        w_ref = search_turn_rate(elapsed, *self._search())
        est = self._controller.estimates
        u_com, u_dif = self._stop_loop.commands(now, v, w, ramp, w_ref, est, law.robot,
                                                settings.stop_gain, settings.stop_decel)
        tau_left, tau_right, saturated = saturate_torques(u_com, u_dif, law.torque_limit)
        self._stop_loop.applied(now, tau_left + tau_right)
        state = zero_output_state(est, v, w, ramp.v_d, self._controller.beta_hat)
        state.update(w_cmd=w_ref, u_com=u_com, u_dif=u_dif, tau_left=tau_left,
                     tau_right=tau_right, saturated=float(saturated), z2=w - w_ref,
                     z3=v - ramp.v_d)
        state.update(self._flags(now, active=False), braking=1.0,
                     searching=float(w_ref != 0.0), v_d_dot=ramp.v_d_dot, dt=dt, kappa=math.nan)
        cmd = (ramp.v_d, w_ref) if self.is_kinematic else None
        return (tau_left, tau_right), cmd, state

    def _search(self) -> tuple[float | None, float, float]:
        """
        Return the stop's search: (side, rate [rad/s], duration [s]) for laws.search_turn_rate.

        Towards the side where the line was last seen; before any valid frame (since the
        start, or since the inputs were dropped on a time jump), once a frame has shown no
        line (the camera looked), to the left at ``start_search_turn_rate``, one full turn
        from the stop's start.
        """
        settings = self.settings
        if self._last_rho is None and self._line_lost and settings.start_search_turn_rate > 0.0:
            rate = settings.start_search_turn_rate
            return 1.0, rate, 2.0 * math.pi / rate
        return self._last_rho, settings.search_turn_rate, settings.search_duration

    def _anchor_stamp(self) -> float | None:
        anchor = self._predictor.anchor
        return None if anchor is None else anchor.stamp

    def _unsafe(self, now: float) -> tuple[str | None, str | None]:
        """(why the odometry is unusable, why the features are) at ``now``; None: usable."""
        return (self._odometry_watch.why_unusable(self._gate.odometry_stamp, now),
                self._feature_watch.why_unusable(self._anchor_stamp(), self._line_lost, now))

    def _flags(self, now: float, active: bool, bad_value: bool = False) -> dict[str, float]:
        anchor_stamp, odom_stamp = self._anchor_stamp(), self._gate.odometry_stamp
        clock_lost = self._clock_watch.lost
        return {
            "active": float(active), "line_lost": float(self._line_lost),
            "stale_odometry": float(clock_lost or self._odometry_watch.stale(odom_stamp, now)),
            "stale_features": float(self._feature_watch.stale(anchor_stamp, self._line_lost,
                                                              now)),
            "bad_value": float(bad_value), "braking": 0.0, "searching": 0.0,
            "clock_lost": float(clock_lost),
            "frame_stamp": math.nan if anchor_stamp is None else anchor_stamp,
            "frame_age": self._feature_watch.age(anchor_stamp, now),
            "odometry_age": self._odometry_watch.age(odom_stamp, now),
        }

    def _zero(self, now: float, bad_value: bool = False, dt: float = math.nan):
        v, w = self._twist if self._gate.odometry_stamp is not None else (math.nan, math.nan)
        state = zero_output_state(self._controller.estimates, v, w, self.profile.v_d,
                                  self._controller.beta_hat)
        state.update(self._flags(now, active=False, bad_value=bad_value), v_d_dot=0.0, dt=dt,
                     kappa=math.nan)
        cmd = (0.0, 0.0) if self.is_kinematic else None
        return (0.0, 0.0), cmd, state
