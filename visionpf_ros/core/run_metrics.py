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
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from visionpf_ros.core.control.controller import ESTIMATE_NAMES

SETTLING_TOLERANCE = 0.05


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


def settling_time(t: np.ndarray, signals: Sequence[np.ndarray],
                  tolerance: float = SETTLING_TOLERANCE) -> float:
    """First sample time from which every signal stays strictly inside ``tolerance``."""
    if t.size == 0:
        return math.nan
    inside = np.ones(t.size, dtype=bool)
    for s in signals:
        inside &= np.abs(s) < tolerance  # NaN counts as outside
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


def compute_metrics(run: RunSeries, tolerance: float = SETTLING_TOLERANCE) -> RunMetrics:
    """Compute a run's metrics (settling time, IAE, torques, final estimates)."""
    feats = run.true_features
    if len(feats):
        rho, theta = feats["rho"], feats["theta"]
        settle = settling_time(feats.t, (rho, theta), tolerance)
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
    return RunMetrics(run.name, run.duration, settle, iae, final_rho, final_theta, peak, rms,
                      **final)


@dataclass
class RunTrace:
    """The samples a run produced, as plain lists (cheap to fill and to pickle)."""

    true_t_ns: list[int] = field(default_factory=list)      # ground-truth features (images)
    true_rho: list[float] = field(default_factory=list)
    true_theta: list[float] = field(default_factory=list)
    torque_left: list[float] = field(default_factory=list)  # one per controller tick
    torque_right: list[float] = field(default_factory=list)
    estimates: dict[str, float] = field(default_factory=dict)  # after the last tick
    frames: int = 0            # detector frames before the end
    frames_with_line: int = 0  # of which the detector found a line
    sim_time: float = 0.0      # [s] simulated
    completed: bool = False    # reached the duration
    loop_wall_time: float = 0.0  # [s] wall time of the closed loop alone (no start-up)


def reversed_settling_time(trace: RunTrace) -> float:
    """
    Settling time onto the line travelled the wrong way (NaN if not).

    |rho| and |theta - pi| below the tolerance to the end: the detector takes as the
    direction of travel the one the camera first faces.
    """
    t = np.asarray(trace.true_t_ns, dtype=np.int64) * 1e-9
    theta = np.asarray(trace.true_theta, dtype=float)
    flipped = np.angle(-np.exp(1j * theta))  # theta - pi, wrapped to (-pi, pi]
    return settling_time(t, (np.asarray(trace.true_rho, dtype=float), flipped))


def trace_metrics(trace: RunTrace, name: str = "run") -> RunMetrics:
    """Compute a trace's metrics, as the experiment computes a bag's."""
    t = np.asarray(trace.true_t_ns, dtype=np.int64) * 1e-9
    n = len(trace.torque_left)
    run = RunSeries(
        name=name, pose=Series.empty(("x", "y", "yaw")),
        true_features=Series(t, {"rho": np.asarray(trace.true_rho, dtype=float),
                                 "theta": np.asarray(trace.true_theta, dtype=float)}),
        state=Series(np.zeros(1), {k: np.asarray([v]) for k, v in trace.estimates.items()}),
        torques=Series(np.zeros(n), {"tau_left": np.asarray(trace.torque_left, dtype=float),
                                     "tau_right": np.asarray(trace.torque_right, dtype=float)}))
    return compute_metrics(run)
