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
Curved-track evaluation (docs/curved_paths.md, "Track experiment"), from the bags alone.

For a run on a curved path (sim_node ``path_type`` arc or waypoints) it reads
``/sim/ground_truth/path_error`` (x = signed cross-track d [m], y = heading error [rad],
z = arc length s [m]), the true pose and ``/controller/state``'s ``line_lost`` flag, and
gives per case:

- RMS and max |d| over one lap from the moment the first bend is reached (the robot starts
  off the tape, so this still holds the end of the approach and the adaptation's transient);
- RMS and max |d| over one lap from the end of the first bend on (converged);
- the time of that lap [s]; the number of line-lost events (0 -> 1 edges of ``line_lost``).

Figures: the path and every case's trace in the plane; d against the unwrapped arc length,
with the bends shaded.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path as FilePath
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from visionpf_ros import topics  # noqa: E402
from visionpf_ros.core.geometry.path import Path, path_from_parameters  # noqa: E402
from visionpf_ros.recording.bag_reader import read_bag  # noqa: E402

PATH_ERROR_TOPIC = topics.absolute(topics.GROUND_TRUTH_PATH_ERROR)
POSE_TOPIC = topics.absolute(topics.GROUND_TRUTH_POSE)
STATE_TOPIC = topics.absolute(topics.CONTROLLER_STATE)
FIGURES = {"track": "fig_track_paths.png", "cross_track": "fig_track_cross_track.png"}


@dataclass(frozen=True)
class TrackRun:
    """The time series of one case that the track metrics need (t from the first sample)."""

    name: str
    t: np.ndarray          # [s] of the path-error samples
    d: np.ndarray          # signed cross-track [m]
    s: np.ndarray          # arc length, unwrapped on a closed path [m]
    x: np.ndarray          # true position [m] (pose samples)
    y: np.ndarray
    line_lost_events: int


@dataclass(frozen=True)
class TrackMetrics:
    case: str
    rms_from_first_bend_cm: float
    max_from_first_bend_cm: float
    rms_lap_cm: float        # the lap that starts at the end of the first bend
    max_lap_cm: float
    lap_time_s: float        # of the lap from the first bend
    complete_lap: bool       # the lap after the first bend was completed
    line_lost_events: int


HEADERS = {
    "case": "case",
    "rms_from_first_bend_cm": "RMS d, lap from 1st bend [cm]",
    "max_from_first_bend_cm": "max abs d, lap from 1st bend [cm]",
    "rms_lap_cm": "RMS d, lap after 1st bend [cm]",
    "max_lap_cm": "max abs d, lap after 1st bend [cm]",
    "lap_time_s": "lap time [s]",
    "complete_lap": "lap after 1st bend complete",
    "line_lost_events": "line-lost events",
}


def _seconds(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def load_track_run(bag: str | FilePath, path: Path, name: str) -> TrackRun:
    """Read the path error, the pose and the line-lost flag of one bag."""
    error, pose, lost = [], [], []
    for item in read_bag(bag, topics=[PATH_ERROR_TOPIC, POSE_TOPIC, STATE_TOPIC]):
        msg = item.msg
        if item.topic == PATH_ERROR_TOPIC:
            error.append((_seconds(msg.header), msg.point.x, msg.point.z))
        elif item.topic == POSE_TOPIC:
            pose.append((_seconds(msg.header), msg.pose.position.x, msg.pose.position.y))
        else:
            values = dict(zip(msg.name, msg.position))
            lost.append((_seconds(msg.header), values.get("line_lost", 0.0)))
    error.sort()
    pose.sort()
    lost.sort()
    e = np.asarray(error, dtype=float).reshape(-1, 3)
    p = np.asarray(pose, dtype=float).reshape(-1, 3)
    flags = np.asarray([v for _, v in lost], dtype=float) > 0.5
    first = 1 if flags.size and flags[0] else 0
    events = int(np.count_nonzero(flags[1:] & ~flags[:-1]) + first)
    s = e[:, 2]
    if path.closed and s.size:
        s = np.unwrap(s, period=path.length)
    t0 = e[0, 0] if e.size else 0.0
    return TrackRun(name, e[:, 0] - t0, e[:, 1], s, p[:, 1], p[:, 2], events)


def bends(path: Path) -> list[tuple[float, float]]:
    """(start, end) arc lengths [m] of the path's curved segments."""
    out, s = [], 0.0
    for g in path.segments:
        if g.kappa != 0.0:
            out.append((s, s + g.length))
        s += g.length
    return out


def _rms_max(d: np.ndarray) -> tuple[float, float]:
    if d.size == 0:
        return math.nan, math.nan
    return float(np.sqrt(np.mean(d * d)) * 100.0), float(np.max(np.abs(d)) * 100.0)


def _window(run: TrackRun, s_start: float, length: float) -> tuple[np.ndarray, float, bool]:
    """Sample d while s goes from its first pass at s_start over ``length`` metres."""
    reached = np.flatnonzero(run.s >= s_start)
    if reached.size == 0:
        return np.empty(0), math.nan, False
    i0 = int(reached[0])
    done = np.flatnonzero(run.s[i0:] >= run.s[i0] + length)
    i1 = i0 + int(done[0]) if done.size else run.s.size
    lap_time = float(run.t[i1] - run.t[i0]) if done.size else math.nan
    return run.d[i0:i1], lap_time, bool(done.size)


def track_metrics(run: TrackRun, path: Path) -> TrackMetrics:
    """Compute the metrics of the module docstring for one run."""
    curved = bends(path)
    s0 = float(run.s[0]) if run.s.size else 0.0
    # the first bend ahead of the start, in the unwrapped arc length
    starts = sorted(b for b in curved)
    ahead = ([(a, b) for a, b in starts if a >= s0]
             or [(a + path.length, b + path.length) for a, b in starts])
    first_start, first_end = ahead[0] if ahead else (s0, s0)
    lap = path.length if path.closed else max(path.length - first_start, 0.0)
    d1, lap_time, _ = _window(run, first_start, lap)
    d2, _, complete = _window(run, first_end, lap)
    rms1, max1 = _rms_max(d1)
    rms2, max2 = _rms_max(d2)
    return TrackMetrics(run.name, rms1, max1, rms2, max2, lap_time, complete,
                        run.line_lost_events)


def markdown_table(rows: Sequence[TrackMetrics]) -> str:
    names = [f.name for f in fields(TrackMetrics)]
    lines = ["| " + " | ".join(HEADERS[n] for n in names) + " |",
             "|" + "---|" + "---:|" * (len(names) - 1)]
    for r in rows:
        cells = []
        for n in names:
            v = getattr(r, n)
            cells.append(v if isinstance(v, str) else
                         ("yes" if v else "no") if isinstance(v, bool) else
                         str(v) if isinstance(v, int) else
                         "n/a" if not math.isfinite(v) else f"{v:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def csv_table(rows: Sequence[TrackMetrics]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=[f.name for f in fields(TrackMetrics)])
    writer.writeheader()
    for r in rows:
        writer.writerow(asdict(r))
    return out.getvalue()


def plot_track(runs: Sequence[TrackRun], path: Path, output: FilePath) -> dict[str, FilePath]:
    """Write the two figures of the module docstring to ``output``."""
    output.mkdir(parents=True, exist_ok=True)
    s = np.linspace(0.0, path.length, 2000)
    px, py = path.points(s)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(px, py, color="0.75", lw=6, label="tape (path)", solid_capstyle="butt")
    for run in runs:
        ax.plot(run.x, run.y, lw=1.2, label=run.name)
    if runs and runs[0].x.size:
        ax.plot(runs[0].x[0], runs[0].y[0], "ko", ms=4, label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Track: path and robot traces")
    ax.legend(loc="best", fontsize=8)
    files = {"track": output / FIGURES["track"]}
    fig.tight_layout()
    fig.savefig(files["track"], dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    top = max([run.s[-1] for run in runs if run.s.size] + [path.length])
    worst = max([float(np.max(np.abs(run.d))) for run in runs if run.d.size] + [0.05])
    for ax, limit, title in ((axes[0], 1.1 * worst * 100.0, "all cases"),
                             (axes[1], 6.0, "zoom: +-6 cm")):
        for k in range(int(math.ceil(top / path.length)) + 1 if path.closed else 1):
            for a, b in bends(path):
                ax.axvspan(a + k * path.length, b + k * path.length, color="0.92")
        for run in runs:
            ax.plot(run.s, run.d * 100.0, lw=1.0, label=run.name)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylim(-limit, limit)
        ax.set_ylabel("cross-track d [cm]")
        ax.set_title(f"Cross-track error along the track, {title} (d > 0: path to the left)",
                     fontsize=10)
    axes[1].set_xlim(min([float(run.s[0]) for run in runs if run.s.size] + [0.0]), top)
    axes[1].set_xlabel("arc length s [m] (bends shaded)")
    axes[0].legend(loc="best", fontsize=8)
    files["cross_track"] = output / FIGURES["cross_track"]
    fig.tight_layout()
    fig.savefig(files["cross_track"], dpi=120)
    plt.close(fig)
    return files


def evaluate(bags: Mapping[str, FilePath], sim_parameters: Mapping, output: FilePath
             ) -> tuple[str, dict[str, FilePath]] | None:
    """
    Metrics table (markdown) and figures of the runs; None for the straight line.

    ``sim_parameters``: the sim_node section (path_* parameters, with the defaults filled in).
    Writes track_metrics.md and track_metrics.csv next to the figures.
    """
    path = path_from_parameters(sim_parameters)
    if path is None:
        return None
    runs = [load_track_run(bag, path, name) for name, bag in bags.items()]
    rows = [track_metrics(run, path) for run in runs]
    md = markdown_table(rows)
    files = plot_track(runs, path, output)
    (output / "track_metrics.md").write_text(md + "\n", encoding="utf-8")
    (output / "track_metrics.csv").write_text(csv_table(rows), encoding="utf-8")
    files["metrics_md"] = output / "track_metrics.md"
    files["metrics_csv"] = output / "track_metrics.csv"
    return md, files
