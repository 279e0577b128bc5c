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
What one closed-loop run produced and its metrics: plain numpy, for the simulator and the tools.

The sweep's two fidelities fill a :class:`RunTrace` (ground-truth features at the image rate,
one torque per controller tick, the final estimates); the experiment reads a bag into the
:class:`RunSeries` fields. Both get their :class:`RunMetrics` from :func:`compute_metrics`
(docs/experiment.md):

- settling time [s]: the first time after which |rho| and |theta| (ground truth) stay below
  ``tolerance`` (0.05) for the rest of the run; NaN if they are not below it at the end.
- IAE of rho [s]: integral of |rho| over the run (trapezoid on the ground-truth samples).
- peak / RMS wheel torque [N m]: over both wheels' samples of ``wheel_torques``.
- final estimates: the last gamma, q1..q4 of ``controller/state``.

On a curved path (:class:`Path` given) the settling band is the curve band (docs/sweep.md,
"Verdicts on curves"): |rho| below ``tolerance`` and |theta| below pi / 2 (travelling along
the tape, not against it); the 0.05 rad heading band would be broken by the transient of
every curvature step of the tape, so it would measure where the run ends, not convergence.

The track metrics (docs/experiment.md, "Track metrics") read the ground-truth path error
(cross-track d, heading error, arc length s) and the controller's flags:

- the window runs from the first bend ahead of the start (the start itself on a path
  without bends) over one lap (closed path) or to the tape's end (open path: counting stops
  at the first sample past the end, so the coast after it is no error and no line loss);
- cross-track RMS / max |d| [cm] over the window;
- line-lost events: 0 -> 1 edges of ``line_lost`` from the start to the tape's end;
- false-line events: 0 -> 1 edges of "the controller steers on features (not line_lost)
  while |d| > FALSE_LINE_BOUND" once the robot was on the tape (|d| below the bound), up to
  the tape's end: the line it follows is then not the tape;
- end overshoot [m]: where the robot stopped along the path past the open end (negative
  before it); NaN on closed paths and the line;
- saturated ticks [%]: controller ticks whose wheel torque was clipped at its limit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from visionpf_ros.core.control.controller import ESTIMATE_NAMES
from visionpf_ros.core.geometry.path import Path

SETTLING_TOLERANCE = 0.05
# |theta| band of the curve criterion [rad]: heading along the tape's travel direction
CURVE_HEADING_BAND = 0.5 * math.pi
# |d| [m] beyond which a line the controller steers on is not the tape: 3 tape widths of the
# paper's 5 cm tape; the paper's law holds the tape within 3.4 cm through its bends
FALSE_LINE_BOUND = 0.15
# [m] how close to an open path's end arc length counts as its end
END_TOLERANCE = 1e-6


@dataclass
class Series:
    """Samples of named scalars at times ``t`` [s]."""

    t: np.ndarray
    values: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    def __contains__(self, name: str) -> bool:
        return name in self.values

    def __len__(self) -> int:
        return int(self.t.size)

    @classmethod
    def empty(cls, names: tuple[str, ...] = ()) -> "Series":
        return cls(np.zeros(0), {n: np.zeros(0) for n in names})


@dataclass
class RunSeries:
    """The time series of one run that its metrics read (times in sim s from the start)."""

    name: str                  # case or run name
    pose: Series               # x, y [m], yaw [rad] (ground truth)
    true_features: Series      # rho [-], theta [rad] (ground truth, physical camera)
    state: Series              # controller/state fields (core.control.controller.STATE_FIELDS)
    torques: Series            # tau_left, tau_right [N m] (wheel_torques)
    path_error: Series         # d [m], heading [rad], s [m] (ground truth, robot centre)

    @property
    def duration(self) -> float:
        series = (self.pose, self.true_features, self.state, self.torques)
        ends = [s.t[-1] for s in series if len(s)]
        return float(max(ends)) if ends else 0.0


@dataclass(frozen=True)
class RunMetrics:
    case: str
    duration_s: float
    settling_time_s: float
    iae_rho_s: float
    final_rho: float
    final_theta_rad: float
    peak_torque_nm: float
    rms_torque_nm: float
    gamma: float
    q1: float
    q2: float
    q3: float
    q4: float
    # appended columns (the paper's columns above stay as they were)
    robot: str = ""
    cross_track_rms_cm: float = math.nan
    cross_track_max_cm: float = math.nan
    line_lost_events: float = math.nan
    false_line_events: float = math.nan
    end_overshoot_m: float = math.nan
    saturated_ticks_pct: float = math.nan


def settling_time(t: np.ndarray, signals: Sequence[np.ndarray],
                  tolerance: float = SETTLING_TOLERANCE) -> float:
    """First sample time from which every signal stays strictly inside ``tolerance``."""
    return banded_settling_time(t, [(s, tolerance) for s in signals])


def banded_settling_time(t: np.ndarray, bands: Sequence[tuple[np.ndarray, float]]) -> float:
    """First sample time from which every |signal| stays strictly below its own band."""
    if t.size == 0:
        return math.nan
    inside = np.ones(t.size, dtype=bool)
    for s, band in bands:
        inside &= np.abs(s) < band  # NaN counts as outside
    if not inside[-1]:
        return math.nan
    outside = np.flatnonzero(~inside)
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def integral_abs(t: np.ndarray, x: np.ndarray) -> float:
    """Trapezoidal integral of |x| dt (NaN samples skipped)."""
    ok = np.isfinite(x)
    if ok.sum() < 2:
        return math.nan
    y = np.abs(x[ok])
    tt = t[ok]
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(tt)))


def bends(path: Path) -> list[tuple[float, float]]:
    """(start, end) arc lengths [m] of the path's curved segments."""
    out, s = [], 0.0
    for g in path.segments:
        if g.kappa != 0.0:
            out.append((s, s + g.length))
        s += g.length
    return out


def is_curved(path: Path | None) -> bool:
    """Tell whether a path has a bend (the line and straight polylines have none)."""
    return path is not None and bool(bends(path))


def unwrapped_arc_length(s: np.ndarray, path: Path | None) -> np.ndarray:
    """Arc length made continuous over laps of a closed path (NaN samples kept)."""
    s = np.asarray(s, dtype=float)
    if path is None or not path.closed or s.size == 0:
        return s
    out = s.copy()
    ok = np.isfinite(s)
    if ok.any():
        out[ok] = np.unwrap(s[ok], period=path.length)
    return out


def first_bend(path: Path, s0: float) -> tuple[float, float]:
    """(start, end) of the first bend at or ahead of arc length s0 (s0, s0 without bends)."""
    curved = sorted(bends(path))
    ahead = [(a, b) for a, b in curved if a >= s0]
    if not ahead and path.closed:
        ahead = [(a + path.length, b + path.length) for a, b in curved]
    return ahead[0] if ahead else (s0, s0)


def past_end(d: np.ndarray, s: np.ndarray, path: Path | None) -> np.ndarray:
    """Flag the samples past the open path's end: NaN (the ground truth's flag) or s at it."""
    if path is None or path.closed:
        return np.zeros(np.shape(d), dtype=bool)
    return ~np.isfinite(d) | ~(np.asarray(s) < path.length - END_TOLERANCE)


def track_window(d: np.ndarray, s: np.ndarray, path: Path | None, s_start: float,
                 length: float) -> tuple[int, int, bool]:
    """
    Sample range [i0, i1) where s goes from its first pass at s_start over ``length`` m.

    On an open path the range ends at the first sample past the end. Returns (i0, i1,
    done): done when ``length`` was covered (or the open end reached).
    """
    d, s = np.asarray(d, dtype=float), np.asarray(s, dtype=float)
    reached = np.flatnonzero(np.isfinite(d) & (s >= s_start))
    if reached.size == 0:
        return 0, 0, False
    i0 = int(reached[0])
    stop = (s[i0:] >= s[i0] + length) | past_end(d[i0:], s[i0:], path)
    stop[0] = False
    ends = np.flatnonzero(stop)
    return (i0, i0 + int(ends[0]), True) if ends.size else (i0, s.size, False)


def rms_max_cm(d: np.ndarray) -> tuple[float, float]:
    """RMS and max |d| [cm] of the finite samples (NaN when there are none)."""
    d = np.asarray(d, dtype=float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return math.nan, math.nan
    return float(np.sqrt(np.mean(d * d)) * 100.0), float(np.max(np.abs(d)) * 100.0)


def rising_edges(flags: np.ndarray) -> int:
    """Count the False -> True edges; a flag set at the first sample counts as one."""
    flags = np.asarray(flags, dtype=bool)
    if flags.size == 0:
        return 0
    return int(np.count_nonzero(flags[1:] & ~flags[:-1]) + int(flags[0]))


def held(t_from: np.ndarray, values: np.ndarray, t: np.ndarray, before: float) -> np.ndarray:
    """Return the last of ``values`` at or before each time of ``t`` (``before`` until then)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return np.full(np.shape(t), float(before))
    i = np.searchsorted(t_from, t, side="right") - 1
    return np.where(i >= 0, values[np.maximum(i, 0)], before)


def end_overshoot(path: Path | None, x: float, y: float) -> float:
    """Arc length [m] of (x, y) past an open path's end, negative before it; NaN if closed."""
    if path is None or path.closed or not (math.isfinite(x) and math.isfinite(y)):
        return math.nan
    p = path.nearest(x, y)
    if p.beyond_end > 0.0 and p.s >= path.length - END_TOLERANCE:
        return float(p.beyond_end)
    return float(p.s - path.length)


@dataclass(frozen=True)
class TrackErrors:
    """The track metrics of the module docstring (the window's samples as a range)."""

    window: tuple[int, int]     # path-error sample range
    end_time: float             # [s] the tape's open end passed (inf: never, or closed)
    cross_track_rms_cm: float
    cross_track_max_cm: float
    line_lost_events: int
    false_line_events: int
    end_overshoot_m: float


def track_errors(run: RunSeries, path: Path | None) -> TrackErrors:
    """Compute the track metrics of one run on ``path`` (None: the straight line)."""
    err = run.path_error
    if not len(err):
        return TrackErrors((0, 0), math.inf, math.nan, math.nan, 0, 0, math.nan)
    d = err["d"]
    s = unwrapped_arc_length(err["s"], path)
    gone = np.flatnonzero(past_end(d, s, path) & (np.arange(d.size) > 0))
    first_finite = np.flatnonzero(np.isfinite(d))
    # a NaN before the robot ever was on the path is the start beyond its beginning
    gone = gone[gone > (first_finite[0] if first_finite.size else d.size)]
    end_time = float(err.t[gone[0]]) if gone.size else math.inf
    if path is None:
        i0, i1 = 0, d.size
    else:
        s0 = float(s[first_finite[0]]) if first_finite.size else 0.0
        start, _ = first_bend(path, s0)
        length = path.length if path.closed else max(path.length - start, 0.0)
        i0, i1, _ = track_window(d, s, path, start, length)
    rms, peak = rms_max_cm(d[i0:i1])
    state = run.state
    lost = state["line_lost"] > 0.5 if "line_lost" in state else np.zeros(len(state), bool)
    in_time = state.t < end_time
    lost_events = rising_edges(lost[in_time])
    # false line: on the path-error samples, with the controller's flag held between states
    lost_at = held(state.t, lost, err.t, before=1.0) > 0.5
    off = np.abs(np.nan_to_num(d, nan=0.0)) > FALSE_LINE_BOUND
    on_tape = np.flatnonzero(np.isfinite(d) & ~off)
    counted = (err.t < end_time) & (np.arange(d.size) >= (on_tape[0] if on_tape.size
                                                          else d.size))
    false_events = rising_edges((~lost_at & off)[counted])
    overshoot = math.nan
    if len(run.pose):
        overshoot = end_overshoot(path, float(run.pose["x"][-1]), float(run.pose["y"][-1]))
    return TrackErrors((i0, i1), end_time, rms, peak, lost_events, false_events, overshoot)


def saturated_ticks_pct(state: Series) -> float:
    """Percentage of controller ticks (state samples) with a clipped wheel torque."""
    if "saturated" not in state:
        return math.nan
    flags = state["saturated"]
    flags = flags[np.isfinite(flags)]
    return float(100.0 * np.mean(flags > 0.5)) if flags.size else math.nan


def settling_band(path: Path | None, tolerance: float = SETTLING_TOLERANCE) -> float:
    """Return the |theta| band of the settling criterion: the curve band on a curved path."""
    return CURVE_HEADING_BAND if is_curved(path) else tolerance


def compute_metrics(run: RunSeries, tolerance: float = SETTLING_TOLERANCE,
                    path: Path | None = None, robot: str = "") -> RunMetrics:
    """
    Compute a run's metrics (settling time, IAE, torques, final estimates, track metrics).

    ``path``: the tape the robot followed (None: the straight line of the paper).
    """
    feats = run.true_features
    if len(feats):
        rho, theta = feats["rho"], feats["theta"]
        settle = banded_settling_time(feats.t, ((rho, tolerance),
                                                (theta, settling_band(path, tolerance))))
        iae = integral_abs(feats.t, rho)
        final_rho, final_theta = float(rho[-1]), float(theta[-1])
    else:
        settle = iae = final_rho = final_theta = math.nan
    if len(run.torques):
        both = np.concatenate([run.torques["tau_left"], run.torques["tau_right"]])
        peak = float(np.max(np.abs(both)))
        rms = float(np.sqrt(np.mean(both ** 2)))
    else:
        peak = rms = math.nan
    final = {}
    for name in ESTIMATE_NAMES:
        column = run.state.values.get(name)
        finite = column[np.isfinite(column)] if column is not None else np.zeros(0)
        final[name] = float(finite[-1]) if finite.size else math.nan
    track = track_errors(run, path)
    no_track = not len(run.path_error)
    return RunMetrics(run.name, run.duration, settle, iae, final_rho, final_theta, peak, rms,
                      **final, robot=robot, cross_track_rms_cm=track.cross_track_rms_cm,
                      cross_track_max_cm=track.cross_track_max_cm,
                      line_lost_events=math.nan if no_track else track.line_lost_events,
                      false_line_events=math.nan if no_track else track.false_line_events,
                      end_overshoot_m=track.end_overshoot_m,
                      saturated_ticks_pct=saturated_ticks_pct(run.state))


@dataclass
class RunTrace:
    """The samples a run produced, as plain lists (cheap to fill and to pickle)."""

    true_t_ns: list[int] = field(default_factory=list)      # ground-truth features (images)
    true_rho: list[float] = field(default_factory=list)
    true_theta: list[float] = field(default_factory=list)
    torque_left: list[float] = field(default_factory=list)  # one per controller tick
    torque_right: list[float] = field(default_factory=list)
    estimates: dict[str, float] = field(default_factory=dict)  # after the last tick
    line_lost: list[bool] = field(default_factory=list)     # the controller's flags, per tick
    saturated: list[bool] = field(default_factory=list)
    # ground truth at every odometry sample: the pose and the error to the followed tape
    truth_t_ns: list[int] = field(default_factory=list)
    pose_x: list[float] = field(default_factory=list)
    pose_y: list[float] = field(default_factory=list)
    pose_yaw: list[float] = field(default_factory=list)
    path_d: list[float] = field(default_factory=list)        # cross-track [m] (NaN off an end)
    path_heading: list[float] = field(default_factory=list)
    path_s: list[float] = field(default_factory=list)
    frames: int = 0            # detector frames before the end
    frames_with_line: int = 0  # of which the detector found a line
    sim_time: float = 0.0      # [s] simulated
    completed: bool = False    # reached the duration
    loop_wall_time: float = 0.0  # [s] wall time of the closed loop alone (no start-up)
    control_period: float = 0.01  # [s] between the controller's ticks


def reversed_settling_time(trace: RunTrace, path: Path | None = None) -> float:
    """
    Settling time onto the line travelled the wrong way (NaN if not).

    |rho| and |theta - pi| below their bands to the end (the curve band on a curved
    ``path``): the detector takes as the direction of travel the one the camera first faces.
    """
    t = np.asarray(trace.true_t_ns, dtype=np.int64) * 1e-9
    theta = np.asarray(trace.true_theta, dtype=float)
    flipped = np.angle(-np.exp(1j * theta))  # theta - pi, wrapped to (-pi, pi]
    return banded_settling_time(t, ((np.asarray(trace.true_rho, dtype=float),
                                     SETTLING_TOLERANCE), (flipped, settling_band(path))))


def trace_metrics(trace: RunTrace, name: str = "run", path: Path | None = None) -> RunMetrics:
    """Compute a trace's metrics, as the experiment computes a bag's (``path``: the tape's)."""
    t = np.asarray(trace.true_t_ns, dtype=np.int64) * 1e-9
    n = len(trace.torque_left)
    # the controller's ticks: t = k T_control, k = 1..n (its timer's first fires one period in)
    ticks = np.arange(1, n + 1) * trace.control_period
    state = {k: np.full(max(n, 1), np.nan) for k in trace.estimates}
    for k, v in trace.estimates.items():
        state[k][-1] = v
    for flag in ("line_lost", "saturated"):
        if len(getattr(trace, flag)) == n and n:
            state[flag] = np.asarray(getattr(trace, flag), dtype=float)
    truth_t = np.asarray(trace.truth_t_ns, dtype=np.int64) * 1e-9
    run = RunSeries(
        name=name, pose=Series(truth_t, {"x": np.asarray(trace.pose_x, dtype=float),
                                         "y": np.asarray(trace.pose_y, dtype=float),
                                         "yaw": np.asarray(trace.pose_yaw, dtype=float)}),
        true_features=Series(t, {"rho": np.asarray(trace.true_rho, dtype=float),
                                 "theta": np.asarray(trace.true_theta, dtype=float)}),
        state=Series(ticks if n else np.zeros(1), state),
        torques=Series(np.zeros(n), {"tau_left": np.asarray(trace.torque_left, dtype=float),
                                     "tau_right": np.asarray(trace.torque_right, dtype=float)}),
        path_error=Series(truth_t, {"d": np.asarray(trace.path_d, dtype=float),
                                    "heading": np.asarray(trace.path_heading, dtype=float),
                                    "s": np.asarray(trace.path_s, dtype=float)}))
    return compute_metrics(run, path=path)
