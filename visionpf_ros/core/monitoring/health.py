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
Node health without ROS: O(1) trackers fed from the hot paths and OK/WARN/ERROR decisions.

A node feeds :class:`RateTracker` and :class:`Accumulator` with one call per event (a few
additions, no allocation); its 1 Hz diagnostics timer takes a :meth:`window` of each and turns
them into :class:`Status` records with the ``*_status`` functions below. The node shell
(``visionpf_ros.nodes.diagnostics``) converts a :class:`Status` into a
``diagnostic_msgs/DiagnosticStatus`` on ``/diagnostics``. Levels are diagnostic_msgs' bytes.
Every decision (thresholds, messages, key names) lives here, so it is tested without DDS.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Optional, Sequence

OK, WARN, ERROR, STALE = 0, 1, 2, 3  # diagnostic_msgs/DiagnosticStatus levels
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def format_value(value: object) -> str:
    """Format a key-value's text: floats with 4 significant digits, booleans as true/false."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    return str(value)


@dataclass(frozen=True)
class Status:
    """One named status: a level, a one-line message and ordered key-values (as text)."""

    name: str
    level: int
    message: str
    values: tuple[tuple[str, str], ...] = ()
    hardware_id: str = ""

    def value(self, key: str) -> str:
        """Return the text of ``key`` (KeyError when absent)."""
        for k, v in self.values:
            if k == key:
                return v
        raise KeyError(key)


@dataclass
class StatusBuilder:
    """Collects key-values and problems; the message names the problems of the worst level."""

    name: str
    hardware_id: str = ""
    level: int = OK
    _problems: list[tuple[int, str]] = field(default_factory=list)
    _values: list[tuple[str, str]] = field(default_factory=list)

    def add(self, key: str, value: object) -> "StatusBuilder":
        self._values.append((key, format_value(value)))
        return self

    def problem(self, level: int, message: str) -> "StatusBuilder":
        self.level = max(self.level, level)
        self._problems.append((level, message))
        return self

    def warn(self, message: str) -> "StatusBuilder":
        return self.problem(WARN, message)

    def error(self, message: str) -> "StatusBuilder":
        return self.problem(ERROR, message)

    def build(self, ok_message: str = "OK") -> Status:
        worst = [m for lvl, m in self._problems if lvl == self.level]
        message = "; ".join(worst) if worst else ok_message
        return Status(self.name, self.level, message, tuple(self._values), self.hardware_id)


@dataclass(frozen=True)
class RateStats:
    """Events of one window: count, rate [1/s] and the spread of their intervals [s]."""

    count: int
    duration: float        # [s] of the window
    rate: float            # count / duration (nan for an empty window)
    mean_interval: float   # nan with fewer than two events
    std_interval: float
    max_interval: float
    since_last: float      # [s] from the newest event to the window's end (inf: none ever)


class RateTracker:
    """Counts events and their intervals; :meth:`tick` is O(1) and allocation-free."""

    def __init__(self) -> None:
        self._last: Optional[float] = None
        self._window_start: Optional[float] = None
        self.total = 0
        self._reset()

    def _reset(self) -> None:
        self._n = 0
        self._n_dt = 0
        self._sum_dt = self._sum_dt2 = 0.0
        self._max_dt = 0.0

    def tick(self, t: float) -> None:
        """One event at time ``t`` [s]."""
        if self._last is not None:
            dt = t - self._last
            self._n_dt += 1
            self._sum_dt += dt
            self._sum_dt2 += dt * dt
            if dt > self._max_dt:
                self._max_dt = dt
        if self._window_start is None:
            self._window_start = t
        self._last = t
        self._n += 1
        self.total += 1

    def window(self, now: float) -> RateStats:
        """Return the statistics since the last window or the first event; start a new one."""
        start = now if self._window_start is None else self._window_start
        duration = max(now - start, 0.0)
        n, m = self._n, self._n_dt
        mean = self._sum_dt / m if m else math.nan
        var = max(self._sum_dt2 / m - mean * mean, 0.0) if m else math.nan
        stats = RateStats(
            count=n, duration=duration, rate=n / duration if duration > 0.0 else math.nan,
            mean_interval=mean, std_interval=math.sqrt(var) if m else math.nan,
            max_interval=self._max_dt if m else math.nan,
            since_last=math.inf if self._last is None else max(now - self._last, 0.0))
        self._reset()
        self._window_start = now
        return stats


@dataclass(frozen=True)
class AccStats:
    """Samples of one window: count, mean, max and the newest value."""

    count: int
    mean: float
    max: float
    last: float


class Accumulator:
    """Mean and max of a quantity over a window; :meth:`add` is O(1)."""

    def __init__(self) -> None:
        self.last = math.nan
        self._n, self._sum, self._max = 0, 0.0, -math.inf

    def add(self, x: float) -> None:
        self._n += 1
        self._sum += x
        if x > self._max:
            self._max = x
        self.last = x

    def window(self) -> AccStats:
        """Statistics since the previous window, then start a new one."""
        n = self._n
        stats = AccStats(n, self._sum / n if n else math.nan, self._max if n else math.nan,
                         self.last)
        self._n, self._sum, self._max = 0, 0.0, -math.inf
        return stats


class WarningThrottle:
    """
    Rate-limits warnings per kind: :meth:`due` is True at most once per period and kind.

    rclpy's ``throttle_duration_sec`` is per call site: one site that warns about several
    problems would let the frequent one hide the others.
    """

    def __init__(self, period: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.period = period
        self._clock = clock
        self._last: dict[str, float] = {}

    def due(self, kind: str, period: Optional[float] = None) -> bool:
        """Tell whether a warning of ``kind`` may go out now (and note that it does)."""
        now = self._clock()
        if now - self._last.get(kind, -math.inf) < (self.period if period is None else period):
            return False
        self._last[kind] = now
        return True


def check_rate(b: StatusBuilder, what: str, stats: RateStats, expected: Optional[float],
               low_fraction: float = 0.5) -> None:
    """Rate key-values, and a WARN below ``low_fraction`` of the ``expected`` rate [1/s]."""
    b.add(f"{what} rate [Hz]", stats.rate)
    if expected is not None and stats.count and stats.duration > 0.0 \
            and stats.rate < low_fraction * expected:
        b.warn(f"{what} rate {stats.rate:.3g} Hz (expected {expected:.3g} Hz)")


# ---- the nodes' decisions ------------------------------------------------------------------
#: the detector warns after this long without an image [s of the node's clock]
IMAGE_SILENCE_WARN = 2.0


def detector_status(name: str, frames: RateStats, processing: AccStats, confidence: AccStats,
                    found: int, last_found: Optional[bool], no_line_reason: str,
                    camera_problem: str, hardware_id: str = "") -> Status:
    """
    Build the line detector's status: frames, processing time [s], confidence, line in view.

    WARN while the newest frame had no line (with the detector's reason), while no image came
    for ``IMAGE_SILENCE_WARN`` s, or before the first image; ERROR while the CameraInfo is
    missing or unusable and images arrive (every frame is then dropped).
    """
    b = StatusBuilder(name, hardware_id)
    check_rate(b, "frame", frames, None)
    b.add("frames", frames.count)
    b.add("frames with a line", found)
    b.add("processing mean [ms]", 1e3 * processing.mean)
    b.add("processing max [ms]", 1e3 * processing.max)
    b.add("confidence mean", confidence.mean)
    b.add("confidence last", confidence.last)
    b.add("line in view", bool(last_found))
    b.add("last no-line reason", no_line_reason or "-")
    b.add("camera_info", camera_problem or "ok")
    if last_found is None:
        b.warn("no image received yet")
    elif frames.since_last > IMAGE_SILENCE_WARN:
        b.warn(f"no image for {frames.since_last:.1f} s")
    if camera_problem and last_found is not None:
        b.error(camera_problem)
    if last_found is False:
        b.warn(f"no line: {no_line_reason}" if no_line_reason else "no line")
    return b.build("line in view")


class DetectorHealth:
    """The line detector's counters: :meth:`frame` per frame (O(1)), :meth:`status` at 1 Hz."""

    def __init__(self) -> None:
        self.frames = RateTracker()
        self.processing = Accumulator()
        self.confidence = Accumulator()
        self._found_in_window = 0
        self.last_found: Optional[bool] = None
        self.no_line_reason = ""

    def frame(self, now: float, seconds: float, found: bool, confidence: float,
              reason: str) -> None:
        """Count a frame at ``now`` [s, node clock] that took ``seconds`` of wall time."""
        self.frames.tick(now)
        self.processing.add(seconds)
        self.confidence.add(confidence)
        self.last_found = found
        if found:
            self._found_in_window += 1
        else:
            self.no_line_reason = reason

    def status(self, name: str, now: float, camera_problem: str,
               hardware_id: str = "") -> Status:
        """Return :func:`detector_status` of the window ending at ``now``; start a new one."""
        found, self._found_in_window = self._found_in_window, 0
        return detector_status(name, self.frames.window(now), self.processing.window(),
                               self.confidence.window(), found, self.last_found,
                               self.no_line_reason, camera_problem, hardware_id)


def recorder_status(name: str, messages: RateStats, bytes_received: int, bytes_on_disk: int,
                    topics: int, lost_total: int, lost_new: int, write_errors: int,
                    backlog: int, writer_error: str, closed: bool, path: str,
                    hardware_id: str = "") -> Status:
    """
    Build the recorder's status: message rate, bytes, drops.

    ``lost_*``: messages dropped (middleware reports, sequence gaps, writes after a failure;
    recording/losses.py), in total and new in this window. WARN on new drops; ERROR when a
    write failed, the writer thread stopped, or the bag is closed while the node runs.
    """
    b = StatusBuilder(name, hardware_id)
    check_rate(b, "message", messages, None)
    b.add("messages", messages.count)
    b.add("topics", topics)
    b.add("bytes received", bytes_received)
    b.add("bytes on disk", bytes_on_disk)
    b.add("writer backlog", backlog)
    b.add("messages dropped", lost_total)
    b.add("write errors", write_errors)
    b.add("bag", path)
    if lost_new:
        b.warn(f"{lost_new} messages dropped in the last window")
    if write_errors:
        b.error(f"{write_errors} messages could not be written")
    if writer_error:
        b.error(f"bag writer failed: {writer_error}")
    if closed:
        b.error("bag closed")
    return b.build("recording")


#: the controller warns when a tick interval exceeds the period by this fraction
TICK_LATE_FRACTION = 0.5


def controller_status(name: str, state: str, ticks: RateStats, period: float,
                      unsafe_reason: Optional[str], odometry_age: float, frame_age: float,
                      saturated: int, adapting: int, mode: str,
                      estimates: Mapping[str, float], hardware_id: str = "",
                      clock_lost: bool = False, time_base: Optional[str] = None) -> Status:
    """
    Build the controller's status: lifecycle state, tick rate and jitter, data ages, safety.

    ``ticks`` are the timer's ticks in the node's clock, ``saturated`` / ``adapting`` the
    number of ticks of the window with saturated torques / adaptation running. WARN while
    inactive (zero torque), while unsafe (zero torque: no or stale data), when the tick rate
    falls below half of 1 / ``period`` or one tick came more than half a period late.
    ERROR while the node's clock stands still (``clock_lost``: the watchdog publishes zero
    torque) and while the inputs are stamped on another clock (``time_base``: why).
    """
    b = StatusBuilder(name, hardware_id)
    b.add("lifecycle state", state)
    b.add("mode", mode)
    check_rate(b, "tick", ticks, 1.0 / period)
    b.add("tick period mean [ms]", 1e3 * ticks.mean_interval)
    b.add("tick jitter std [ms]", 1e3 * ticks.std_interval)
    b.add("tick period max [ms]", 1e3 * ticks.max_interval)
    b.add("odometry age [s]", odometry_age)
    b.add("frame age [s]", frame_age)
    b.add("safety", unsafe_reason or "ok")
    n = max(ticks.count, 1)
    b.add("saturated ticks [%]", 100.0 * saturated / n if ticks.count else math.nan)
    b.add("adaptation", "on" if adapting else "off")
    b.add("adapting ticks [%]", 100.0 * adapting / n if ticks.count else math.nan)
    for key, value in estimates.items():
        b.add(f"estimate {key}", float(value))
    if state != "active":
        b.warn(f"{state}: zero torque")
    elif unsafe_reason:
        b.warn(f"zero torque: {unsafe_reason}")
    if ticks.count >= 2 and ticks.max_interval > (1.0 + TICK_LATE_FRACTION) * period:
        b.warn(f"a tick came {1e3 * (ticks.max_interval - period):.1f} ms late")
    b.add("clock", "lost" if clock_lost else "running")
    if clock_lost:
        b.error("the node's clock stands still (no /clock: is the simulator running?): "
                "zero torque on the wall clock")
    if time_base:
        b.error(time_base)
    return b.build("controlling")


class ControllerHealth:
    """The controller's counters: :meth:`tick` per control tick (O(1)), :meth:`status` at 1 Hz."""

    def __init__(self) -> None:
        self.ticks = RateTracker()
        self._saturated = self._adapting = 0

    def tick(self, now: float, state: Mapping[str, float]) -> None:
        """Count a tick at ``now`` [s, node clock] with its state flags."""
        self.ticks.tick(now)
        self._saturated += state.get("saturated", 0.0) > 0.0
        self._adapting += state.get("adapting", 0.0) > 0.0

    def status(self, name: str, now: float, lifecycle: str, config: Any,
               supervisor: Any = None, hardware_id: str = "") -> Status:
        """
        Return :func:`controller_status` of the window ending at ``now``; start a new one.

        ``config``: the ``SupervisorConfig`` of the parameters (control period, mode);
        ``supervisor``: the configured ``ControllerSupervisor`` (its safety reason, data
        stamps and estimates), None while unconfigured.
        """
        period, mode = config.settings.control_period, config.controller.mode.value
        saturated, adapting = self._saturated, self._adapting
        self._saturated = self._adapting = 0
        reason, odom, frame, estimates = "not configured", math.inf, math.inf, {}
        clock_lost, time_base = False, None
        if supervisor is not None:
            reason = supervisor.unsafe_reason
            odom = _age(now, supervisor.odometry_stamp)
            frame = _age(now, supervisor.frame_stamp)
            estimates = supervisor.controller.estimates.as_dict()
            clock_lost, time_base = supervisor.clock_lost, supervisor.time_base_problem
        return controller_status(name, lifecycle, self.ticks.window(now), period, reason, odom,
                                 frame, saturated, adapting, mode, estimates, hardware_id,
                                 clock_lost, time_base)


def _age(now: float, stamp: Optional[float]) -> float:
    return math.inf if stamp is None else now - stamp


def simulator_status(name: str, timing_mode: str, sim_time: float, sim_elapsed: float,
                     wall_elapsed: float, feature_waits: int, torque_waits: int,
                     timeouts: int, wait_wall: float, finished: bool,
                     hardware_id: str = "") -> Status:
    """
    Build the simulator's status: real-time factor and lockstep waits over one window.

    ``sim_elapsed`` / ``wall_elapsed``: sim and wall seconds of the window; ``*_waits``: how
    often the lockstep waited for line features / torques, ``timeouts`` how often it gave up
    waiting, ``wait_wall`` the wall seconds spent waiting. WARN on a lockstep timeout (a node
    missed its deadline: its data was held).
    """
    b = StatusBuilder(name, hardware_id)
    b.add("timing mode", timing_mode)
    b.add("sim time [s]", sim_time)
    rtf = sim_elapsed / wall_elapsed if wall_elapsed > 0.0 else math.nan
    b.add("real-time factor", rtf)
    b.add("lockstep feature waits", feature_waits)
    b.add("lockstep torque waits", torque_waits)
    b.add("lockstep timeouts", timeouts)
    b.add("lockstep wait [% of wall]",
          100.0 * wait_wall / wall_elapsed if wall_elapsed > 0.0 else math.nan)
    b.add("finished", finished)
    if timeouts:
        b.warn(f"{timeouts} lockstep timeouts (a node did not answer in time)")
    return b.build("finished" if finished else "running")


class LockstepHealth:
    """
    The simulator's counters: lockstep waits and timeouts, and the window's sim and wall time.

    The node calls :meth:`wait_begins` / :meth:`wait_ends` around each lockstep wait and
    :meth:`timed_out` when one gave up; :meth:`status` at 1 Hz.
    """

    def __init__(self, sim_ns: int = 0, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._waits = {"features": 0, "torque": 0}
        self._timeouts = 0
        self._wait_wall = 0.0
        self._wait_started: Optional[float] = None
        self._window = (clock(), sim_ns)

    def wait_begins(self, what: str) -> None:
        """Note that a wait for ``what`` ("features" or "torque") begins."""
        self._waits[what] += 1
        self._wait_started = self._clock()

    def wait_ends(self) -> None:
        """Note that the current wait, if any, ends."""
        if self._wait_started is not None:
            self._wait_wall += self._clock() - self._wait_started
            self._wait_started = None

    def timed_out(self) -> None:
        """Note that a wait gave up."""
        self._timeouts += 1

    def status(self, name: str, timing_mode: str, sim_ns: int, finished: bool,
               hardware_id: str = "") -> Status:
        """Return :func:`simulator_status` of the window ending now; start a new one."""
        wall = self._clock()
        (wall0, sim0_ns), self._window = self._window, (wall, sim_ns)
        status = simulator_status(name, timing_mode, sim_ns / 1e9, (sim_ns - sim0_ns) / 1e9,
                                  wall - wall0, self._waits["features"], self._waits["torque"],
                                  self._timeouts, self._wait_wall, finished, hardware_id)
        self._waits = {"features": 0, "torque": 0}
        self._timeouts, self._wait_wall = 0, 0.0
        return status


def publishers_status(name: str, topic: str, publishers: Sequence[str],
                      hardware_id: str = "") -> Status:
    """
    Build the status of a topic that must have one publisher: ERROR with more than one.

    ``publishers``: the nodes publishing on ``topic`` (two controllers' torques interleave at
    the robot).
    """
    b = StatusBuilder(name, hardware_id)
    b.add("topic", topic)
    b.add("publishers", len(publishers))
    b.add("publishing nodes", ", ".join(publishers) or "-")
    if len(publishers) > 1:
        b.error(more_publishers(topic, publishers))
    return b.build("one publisher" if publishers else "no publisher yet")


def more_publishers(topic: str, publishers: Sequence[str]) -> str:
    """Return the line that names the publishers of a topic that must have only one."""
    return (f"{len(publishers)} publishers on {topic} ({', '.join(publishers)}): their "
            "commands interleave; stop all but one")


class SinglePublisherWatch:
    """A topic that must have one publisher: :meth:`update` returns a log line when more begin."""

    def __init__(self) -> None:
        self._several = False

    def update(self, topic: str, publishers: Sequence[str]) -> Optional[str]:
        """Note the current ``publishers``; the line to log when there just became several."""
        several = len(publishers) > 1
        began = several and not self._several
        self._several = several
        return more_publishers(topic, publishers) if began else None


#: the visualizer's inputs, in the order of its status' key-values
VISUALIZER_INPUTS = ("odometry", "line features", "controller state", "ground truth pose",
                     "ground truth features")


def visualizer_status(name: str, received: Mapping[str, int], odometry_ever: bool,
                      published: Mapping[str, int], hardware_id: str = "") -> Status:
    """
    Build the visualizer's status: messages per input and marker arrays per frame in a window.

    WARN before the first odometry (no markers: every marker is drawn from a pose).
    """
    b = StatusBuilder(name, hardware_id)
    for kind in VISUALIZER_INPUTS:
        b.add(f"{kind} messages", received.get(kind, 0))
    for frame, count in published.items():
        b.add(f"marker arrays in {frame}", count)
    if not odometry_ever:
        b.warn("no odometry yet: no markers")
    return b.build("publishing markers")


class VisualizerHealth:
    """The visualizer's counters: :meth:`received`, :meth:`published` (O(1)), :meth:`status`."""

    def __init__(self, frames: tuple[str, ...]) -> None:
        self._frames = frames
        self._received: dict[str, int] = {}
        self._published = dict.fromkeys(frames, 0)
        self._odometry_ever = False

    def received(self, kind: str) -> None:
        """Count a message of input ``kind`` (VISUALIZER_INPUTS)."""
        self._received[kind] = self._received.get(kind, 0) + 1
        self._odometry_ever = self._odometry_ever or kind == "odometry"

    def published(self, frame: str) -> None:
        """Count a MarkerArray published in ``frame``."""
        self._published[frame] += 1

    def status(self, name: str, hardware_id: str = "") -> Status:
        """Return :func:`visualizer_status` of the window ending now; start a new one."""
        status = visualizer_status(name, self._received, self._odometry_ever, self._published,
                                   hardware_id)
        self._received, self._published = {}, dict.fromkeys(self._frames, 0)
        return status


def key_values(status: Status) -> Mapping[str, str]:
    """Return the key-values as a dict (for readers and tests)."""
    return dict(status.values)
