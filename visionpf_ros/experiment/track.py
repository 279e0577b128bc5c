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

For a run on a curved path it reads ``/sim/ground_truth/path_error`` (x = signed
cross-track d [m], y = heading error [rad], z = arc length s [m]), the true pose and
``/controller/state``'s ``line_lost`` flag (``experiment.bagdata.load_run``), and gives per
case (the windows are ``core.run_metrics``'s, docs/experiment.md "Track metrics"):

- RMS and max |d| from the moment the first bend is reached over one lap (closed path) or
  to the tape's end (open path) (the robot starts off the tape, so this still holds the end
  of the approach and the adaptation's transient);
- RMS and max |d| over the same span from the end of the first bend on (converged);
- the time of that lap [s]; the number of line-lost events up to the tape's end.

Figures: the path and every case's trace in the plane; d against the unwrapped arc length,
with the bends shaded.
"""
from __future__ import annotations

import csv
import io
import math
import tempfile
from dataclasses import asdict, dataclass, fields
from pathlib import Path as FilePath
from typing import Any, Mapping, Sequence

import numpy as np

from visionpf_ros.core.geometry.path import Path, path_from_parameters
from visionpf_ros.core.run_metrics import (bends, first_bend, rms_max_cm, track_errors,
                                           track_window, unwrapped_arc_length)

FIGURES = {"track": "fig_track_paths.png", "cross_track": "fig_track_cross_track.png"}

__all__ = ["bends", "TrackRun", "TrackMetrics", "track_metrics", "tape_path", "run_path",
           "evaluate"]


@dataclass(frozen=True)
class TrackRun:
    """The time series of one case that the track metrics need (t from the first sample)."""

    name: str
    t: np.ndarray          # [s] of the path-error samples
    d: np.ndarray          # signed cross-track [m] (NaN past an open end)
    s: np.ndarray          # arc length, unwrapped on a closed path [m]
    x: np.ndarray          # true position [m] (pose samples)
    y: np.ndarray
    line_lost_events: int  # up to the tape's end


@dataclass(frozen=True)
class TrackMetrics:
    case: str
    rms_from_first_bend_cm: float
    max_from_first_bend_cm: float
    rms_lap_cm: float        # the lap that starts at the end of the first bend
    max_lap_cm: float
    lap_time_s: float        # of the lap from the first bend
    complete_lap: bool       # the lap after the first bend was completed (or the end reached)
    line_lost_events: int


HEADERS = {
    "case": "case",
    "rms_from_first_bend_cm": "RMS d, from 1st bend [cm]",
    "max_from_first_bend_cm": "max abs d, from 1st bend [cm]",
    "rms_lap_cm": "RMS d, after 1st bend [cm]",
    "max_lap_cm": "max abs d, after 1st bend [cm]",
    "lap_time_s": "lap time [s]",
    "complete_lap": "lap (or tape) after 1st bend complete",
    "line_lost_events": "line-lost events",
}


def tape_path(sim_parameters: Mapping[str, Any]) -> Path | None:
    """
    Return the tape the simulator's parameters lay (None: a straight line).

    Its ``world_file``'s first tape (read through the ``world`` plug-in), else the path_*
    parameters. ValueError for a world or path that cannot be used.
    """
    world = _world(sim_parameters)
    if world is not None:
        return world.main_tape.path
    return path_from_parameters(sim_parameters)


def _world(sim_parameters: Mapping[str, Any]) -> Any:
    """Return the world of sim_node's ``world_file`` (None without one)."""
    file = sim_parameters.get("world_file") or ""
    if not file:
        return None
    from visionpf_ros import plugins

    try:
        return plugins.world_files().load_world(file)
    except plugins.PluginError as exc:
        raise ValueError(str(exc)) from None


def sim_parameters_of(metadata: Mapping[str, str]) -> dict[str, Any] | None:
    """Return the sim_node parameters of a bag's run metadata (None when it holds none)."""
    from visionpf_ros.bringup import params as paramfile

    text = metadata.get("parameters_yaml", "")
    if not text.strip():
        return None
    with tempfile.TemporaryDirectory(prefix="visionpf_run_") as folder:
        file = FilePath(folder) / "params.yaml"
        file.write_text(text, encoding="utf-8")
        try:
            tree = paramfile.load_parameter_file(file)
        except (OSError, ValueError):
            return None
    return paramfile.node_parameters(tree, "sim_node")


def run_path(run: Any) -> Path | None:
    """Return the tape of a recorded run (``RunData``), from its parameters; None: the line."""
    tape = run_tape(run)
    return tape if isinstance(tape, Path) else None


def run_tape(run: Any) -> Path | tuple[float, float]:
    """Return a recorded run's tape: its path, or (a, b) of its line y = a x + b."""
    sim = sim_parameters_of(getattr(run, "metadata", {}) or {}) or {}
    try:
        path = tape_path(sim)
        world = _world(sim)
    except (ValueError, OSError):
        path = world = None
    if path is not None:
        return path
    if world is not None:
        a, b, _ = world.main_tape.line_parameters
        return float(a), float(b)
    return float(sim.get("line_a", 1.0)), float(sim.get("line_b", 0.0))


def track_run(run: Any, path: Path) -> TrackRun:
    """Return the track series of a recorded run (``RunData``) on ``path``."""
    err = run.path_error
    t = err.t if len(err) else np.zeros(0)
    d = err["d"] if len(err) else np.zeros(0)
    s = unwrapped_arc_length(err["s"], path) if len(err) else np.zeros(0)
    x = run.pose["x"] if len(run.pose) else np.zeros(0)
    y = run.pose["y"] if len(run.pose) else np.zeros(0)
    return TrackRun(run.name, t, d, s, x, y, track_errors(run, path).line_lost_events)


def track_metrics(run: TrackRun, path: Path) -> TrackMetrics:
    """Compute the metrics of the module docstring for one run."""
    finite = np.flatnonzero(np.isfinite(run.d))
    s0 = float(run.s[finite[0]]) if finite.size else 0.0
    first_start, first_end = first_bend(path, s0)
    lap = path.length if path.closed else max(path.length - first_start, 0.0)
    i0, i1, done = track_window(run.d, run.s, path, first_start, lap)
    lap_time = float(run.t[i1] - run.t[i0]) if done and i1 < run.t.size else math.nan
    lap2 = path.length if path.closed else max(path.length - first_end, 0.0)
    j0, j1, complete = track_window(run.d, run.s, path, first_end, lap2)
    rms1, max1 = rms_max_cm(run.d[i0:i1])
    rms2, max2 = rms_max_cm(run.d[j0:j1])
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


def draw_tape(ax: Any, path: Path | tuple[float, float] | None, lo: float = -2.0,
              hi: float = 2.0) -> None:
    """Draw the tape on ``ax``: the path, or the line y = a x + b (None: y = x), x in [lo, hi]."""
    if not isinstance(path, Path):
        a, b = path or (1.0, 0.0)
        x = np.array([lo, hi])
        text = "x" if a == 1.0 else f"{a:g} x"
        text += f" + {b:g}" if b > 0 else f" - {-b:g}" if b < 0 else ""
        ax.plot(x, a * x + b, "k--", linewidth=0.8, alpha=0.7, label=f"desired path y = {text}")
        return
    px, py = path.points(np.linspace(0.0, path.length, 2000))
    ax.plot(px, py, color="0.75", lw=6, label="tape (path)", solid_capstyle="butt", zorder=0)


def plot_track(runs: Sequence[TrackRun], path: Path, output: FilePath) -> dict[str, FilePath]:
    """Write the two figures of the module docstring to ``output``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    output.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    draw_tape(ax, path)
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
    ends = [float(np.nanmax(run.s)) for run in runs if np.isfinite(run.s).any()]
    top = max(ends + [path.length])
    worst = max([float(np.nanmax(np.abs(run.d))) for run in runs
                 if np.isfinite(run.d).any()] + [0.05])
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
    starts = [float(np.nanmin(run.s)) for run in runs if np.isfinite(run.s).any()]
    axes[1].set_xlim(min(starts + [0.0]), top)
    axes[1].set_xlabel("arc length s [m] (bends shaded)")
    axes[0].legend(loc="best", fontsize=8)
    files["cross_track"] = output / FIGURES["cross_track"]
    fig.tight_layout()
    fig.savefig(files["cross_track"], dpi=120)
    plt.close(fig)
    return files


def _bag_and_namespace(bag: Any) -> tuple[FilePath, str]:
    if isinstance(bag, tuple):
        return FilePath(bag[0]), bag[1] or "/"
    return FilePath(bag), "/"


def evaluate(bags: Mapping[str, Any], sim_parameters: Mapping, output: FilePath
             ) -> tuple[str, dict[str, FilePath]] | None:
    """
    Metrics table (markdown) and figures of the runs; None for the straight line.

    ``sim_parameters``: the sim_node section (path_* parameters, with the defaults filled in).
    ``bags``: name -> bag, or (bag, robot namespace) for a fleet's robot. Writes
    track_metrics.md and track_metrics.csv next to the figures.
    """
    from visionpf_ros.experiment.bagdata import load_run

    path = tape_path(sim_parameters)
    if path is None:
        return None
    runs = []
    for name, bag in bags.items():
        folder, namespace = _bag_and_namespace(bag)
        runs.append(track_run(load_run(folder, name, namespace=namespace), path))
    rows = [track_metrics(run, path) for run in runs]
    md = markdown_table(rows)
    files = plot_track(runs, path, output)
    (output / "track_metrics.md").write_text(md + "\n", encoding="utf-8")
    (output / "track_metrics.csv").write_text(csv_table(rows), encoding="utf-8")
    files["metrics_md"] = output / "track_metrics.md"
    files["metrics_csv"] = output / "track_metrics.csv"
    return md, files
