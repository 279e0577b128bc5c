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
The paper's figures 4-7 from recorded bags, and the ``plot`` command.

fig 4: paths in the plane against the tape that was there (the run's recorded parameters:
the paper's line y = x, or the curved path); fig 5: rho and theta vs time;
fig 6: parameter estimates vs time with their true values; fig 7: wheel torques vs time.
Everything is drawn from what the bags hold (see bagdata.py).

    plot BAG [BAG ...] [--output DIR]     # BAG: a bag folder or its .mcap file
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from visionpf_ros.core.control.controller import ESTIMATE_NAMES
from visionpf_ros.core.control.laws import Estimates
from visionpf_ros.core.control.robot import RobotParams
from visionpf_ros.core.run_metrics import compute_metrics
from visionpf_ros.experiment.bagdata import RunData, load_run
from visionpf_ros.experiment.metrics import csv_table, markdown_table
from visionpf_ros.experiment.track import draw_tape, run_path, run_tape

FIGURES = {
    4: "fig4_paths.png",
    5: "fig5_errors.png",
    6: "fig6_estimates.png",
    7: "fig7_torques.png",
}
ESTIMATE_LABELS = {
    "gamma": r"$\hat\gamma$ [1/m]",
    "q1": r"$\hat q_1$ [kg m$^2$]",
    "q2": r"$\hat q_2$ [kg m]",
    "q3": r"$\hat q_3$ [m]",
    "q4": r"$\hat q_4$ [kg m]",
}
DPI = 120
# As in the paper's fig. 4, the non-adaptive run is dotted; other runs are solid.
CASE_LINESTYLES = {"nonadaptive": ":", "adaptive": "-", "exact": "-."}


def true_estimates(run: RunData) -> dict[str, float]:
    """
    Return the true gamma, q1..q4 of a run.

    From the run metadata (``true_<name>``) when the experiment recorded them, else the
    paper's robot (m = 10 kg, I = 1 kg m^2, gamma = 1/m).
    """
    default = Estimates.from_model(RobotParams(), 1.0).as_dict()
    out = {}
    for name in ESTIMATE_NAMES:
        try:
            out[name] = float(run.metadata[f"true_{name}"])
        except (KeyError, ValueError):
            out[name] = default[name]
    return out


def _pyplot() -> Any:
    """
    Return matplotlib.pyplot on the file-only Agg backend, imported on first use.

    So importing this module, ``plot --help`` and the bring-up never load matplotlib.
    """
    import matplotlib

    matplotlib.use("Agg")  # files only; no display needed
    import matplotlib.pyplot as plt

    return plt


def _colors(n: int) -> list:
    cycle = _pyplot().rcParams["axes.prop_cycle"].by_key()["color"]
    return [cycle[i % len(cycle)] for i in range(n)]


def _style(runs: Sequence[RunData]) -> list[dict]:
    """Line style per run: colour from the cycle, dash pattern by experiment case."""
    return [{"color": c, "linestyle": CASE_LINESTYLES.get(run.metadata.get("case", ""), "-"),
             "label": f"{run.metadata['robot']}, {run.label}" if run.metadata.get("robot")
             else run.label} for run, c in zip(runs, _colors(len(runs)))]


def tapes(runs: Sequence[RunData]) -> list:
    """Return the distinct tapes of the runs: a ``Path``, or (a, b) of a line y = a x + b."""
    out: list = []
    seen: set[str] = set()
    for run in runs:
        key = run.metadata.get("parameters_yaml", "")
        if key in seen:
            continue
        seen.add(key)
        tape = run_tape(run)
        if not any(_same_tape(tape, t) for t in out):
            out.append(tape)
    return out


def _same_tape(a: Any, b: Any) -> bool:
    if isinstance(a, tuple) or isinstance(b, tuple):
        return a == b
    return a.segments == b.segments and a.closed == b.closed


def plot_paths(runs: Sequence[RunData], path: Path) -> Path:
    fig, ax = _pyplot().subplots(figsize=(6.4, 6.0))
    xs, ys = [], []
    for run, style in zip(runs, _style(runs)):
        if not len(run.pose):
            continue
        x, y = run.pose["x"], run.pose["y"]
        ax.plot(x, y, linewidth=1.8, **style)
        ax.plot(x[:1], y[:1], "o", color=style["color"], markersize=5)
        xs.append(x)
        ys.append(y)
    drawn = tapes(runs)
    for tape in drawn:
        if not isinstance(tape, tuple):
            px, py = tape.points(np.linspace(0.0, tape.length, 400))
            xs.append(px)
            ys.append(py)
    if xs:
        lo = float(min(np.min(np.concatenate(xs)), np.min(np.concatenate(ys)))) - 0.5
        hi = float(max(np.max(np.concatenate(xs)), np.max(np.concatenate(ys)))) + 0.5
    else:
        lo, hi = -2.0, 2.0
    for tape in drawn:
        draw_tape(ax, tape, lo, hi)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Fig. 4: robot paths (ground truth); o = start")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _save(fig, path)


def plot_errors(runs: Sequence[RunData], path: Path) -> Path:
    fig, axes = _pyplot().subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    for run, style in zip(runs, _style(runs)):
        f = run.true_features
        axes[0].plot(f.t, f["rho"], **style)
        axes[1].plot(f.t, f["theta"], **style)
    axes[0].set_ylabel(r"$\rho$ [-] (image plane, f = 1)")
    axes[1].set_ylabel(r"$\theta$ [rad]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title(r"Fig. 5: image features $\rho$, $\theta$ (ground truth) vs time")
    for ax in axes:
        ax.axhline(0.0, color="k", linewidth=0.8, linestyle="--")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    return _save(fig, path)


def plot_estimates(runs: Sequence[RunData], path: Path) -> Path:
    fig, axes = _pyplot().subplots(len(ESTIMATE_NAMES), 1, figsize=(7.0, 9.5), sharex=True)
    truth = true_estimates(runs[0]) if runs else Estimates.from_model(RobotParams(), 1.0).as_dict()
    for run, style in zip(runs, _style(runs)):
        for ax, name in zip(axes, ESTIMATE_NAMES):
            if name in run.state:
                ax.plot(run.state.t, run.state[name], **style)
    for ax, name in zip(axes, ESTIMATE_NAMES):
        ax.axhline(truth[name], color="k", linestyle="--", linewidth=0.8, alpha=0.7,
                   label=f"true {name} = {truth[name]:.3g}")
        ax.set_ylabel(ESTIMATE_LABELS[name])
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="x-small")
    axes[0].set_title("Fig. 6: parameter estimates vs time (dashed: true values)")
    axes[-1].set_xlabel("time [s]")
    return _save(fig, path)


def plot_torques(runs: Sequence[RunData], path: Path) -> Path:
    fig, axes = _pyplot().subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    for run, style in zip(runs, _style(runs)):
        tq = run.torques
        axes[0].plot(tq.t, tq["tau_left"], **style)
        axes[1].plot(tq.t, tq["tau_right"], **style)
    axes[0].set_ylabel(r"$\tau_{left}$ [N m]")
    axes[1].set_ylabel(r"$\tau_{right}$ [N m]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 7: wheel torques (/wheel_torques) vs time")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    _pyplot().close(fig)
    return path


PLOTTERS = {4: plot_paths, 5: plot_errors, 6: plot_estimates, 7: plot_torques}


def plot_all(runs: Sequence[RunData], output_dir: Path,
             figures: Sequence[int] = tuple(FIGURES)) -> dict[int, Path]:
    if not runs:
        raise ValueError("no runs to plot")
    return {n: PLOTTERS[n](runs, output_dir / FIGURES[n]) for n in figures}


def warm_up(runs: Sequence[RunData]) -> None:
    """
    Draw figures 4-7 of ``runs`` and throw them away: matplotlib's first figures cost twice.

    Its lazy imports, fonts and text layout caches are filled by the first drawing in a
    process; the experiment does this while its last case still runs, with a core to spare.
    """
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        plot_all(runs, Path(tmp))


def write_metrics(runs: Sequence[RunData], output_dir: Path) -> tuple[str, Path, Path]:
    """metrics.md and metrics.csv in ``output_dir``; returns (markdown, md path, csv path)."""
    rows = [compute_metrics(run, path=run_path(run), robot=run.metadata.get("robot", ""))
            for run in runs]
    md = markdown_table(rows)
    output_dir.mkdir(parents=True, exist_ok=True)
    md_path, csv_path = output_dir / "metrics.md", output_dir / "metrics.csv"
    md_path.write_text(md, encoding="utf-8")
    csv_path.write_text(csv_table(rows), encoding="utf-8")
    return md, md_path, csv_path


def unique_names(runs: Sequence[RunData]) -> None:
    """Disambiguate equal legend names (e.g. two bags of the same case)."""
    seen: dict[str, int] = {}
    for run in runs:
        seen[run.name] = seen.get(run.name, 0) + 1
    for run in runs:
        if seen[run.name] > 1:
            run.name = f"{run.name} ({run.bag.name})"


def expand_bags(paths: Sequence[Path]) -> list[Path]:
    """Expand a results folder of ``experiment`` (holding ``bags/<case>/``) to its bags."""
    out: list[Path] = []
    for path in paths:
        nested = path / "bags"
        if path.is_dir() and not any(path.glob("*.mcap")) and nested.is_dir():
            out.extend(sorted(p for p in nested.iterdir() if p.is_dir() and any(p.glob("*.mcap"))))
        else:
            out.append(path)
    return out


def main(args: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="plot", description="Draw the paper's figures 4-7 (and the metrics table) from "
        "one or more bags written by the recorder.")
    parser.add_argument("bags", nargs="+", type=Path,
                        help="bag folders, .mcap files, or an experiment's results folder")
    parser.add_argument("--output", "-o", type=Path, default=Path("plots"),
                        help="folder for the PNG files and metrics (default: ./plots)")
    parser.add_argument("--figures", type=int, nargs="+", choices=sorted(FIGURES),
                        default=sorted(FIGURES), help="which figures (default: all)")
    parser.add_argument("--names", nargs="+", default=None,
                        help="legend names, one per bag "
                             "(default: the recorded case or folder name)")
    parser.add_argument("--no-metrics", action="store_true", help="skip metrics.md/metrics.csv")
    opts = parser.parse_args(args)
    bags = expand_bags(opts.bags)
    if opts.names is not None and len(opts.names) != len(bags):
        parser.error(f"--names needs one name per bag ({len(bags)})")
    runs = []
    for i, bag in enumerate(bags):
        if not bag.exists():
            parser.error(f"no such bag: {bag}")
        try:
            runs.append(load_run(bag, opts.names[i] if opts.names else None))
        except (OSError, ValueError, LookupError) as exc:
            print(f"plot: cannot read {bag}: {exc}", file=sys.stderr)
            return 1
    empty = [r.bag for r in runs if not (len(r.pose) or len(r.state) or len(r.torques))]
    if empty:
        print(f"plot: warning: no pose, state or torque messages in {', '.join(map(str, empty))}",
              file=sys.stderr)
    unique_names(runs)
    written = plot_all(runs, opts.output, opts.figures)
    for n, path in written.items():
        print(f"fig {n}: {path}")
    if not opts.no_metrics:
        md, md_path, csv_path = write_metrics(runs, opts.output)
        print(f"metrics: {md_path}, {csv_path}")
        print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
