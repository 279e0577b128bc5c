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
Figures of a sweep (matplotlib, Agg).

Settling time against each factor per law, the convergence region over start distance x
heading, and histograms.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .spec import SweepSpec

COLORS = {"nonadaptive": "tab:blue", "adaptive": "tab:orange", "exact": "tab:green"}
LOG_FACTORS = ("mass_ratio", "inertia_ratio", "gamma_ratio")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _numeric_factors(rows: Sequence[dict[str, Any]], spec: SweepSpec) -> list[str]:
    names = []
    for name, dist in spec.factors.items():
        if dist.kind == "value":
            continue
        values = [r.get(name) for r in rows]
        if values and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            names.append(name)
    return names


def _log_axis(ax, values: Sequence[float]) -> None:
    """Make a log x axis with plain tick labels (0.3, 0.5, 1, 2, 3) instead of powers of ten."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.set_xscale("log")
    lo, hi = min(values), max(values)
    ticks = [v for v in (0.1, 0.2, 0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0) if lo <= v <= hi]
    if ticks:
        ax.set_xticks(ticks)
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())


def settling_vs_factors(rows: Sequence[dict[str, Any]], spec: SweepSpec,
                        path: Path) -> Path | None:
    names = _numeric_factors(rows, spec)
    if not names:
        return None
    plt = _plt()
    cols = min(3, len(names))
    nrows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.3 * nrows), squeeze=False)
    top = spec.duration * 1.04
    for ax, name in zip(axes.flat, names):
        for law in spec.laws:
            group = [r for r in rows if r["law"] == law]
            ok = [r for r in group if r["verdict"] == "converged"]
            bad = [r for r in group if r["verdict"] != "converged"]
            color = COLORS.get(law)
            ax.scatter([r[name] for r in ok], [r["settling_time_s"] for r in ok], s=7,
                       alpha=0.55, color=color, label=law)
            ax.scatter([r[name] for r in bad], [top] * len(bad), s=14, marker="x", alpha=0.7,
                       color=color)
        ax.axhline(spec.duration, color="0.6", lw=0.6, ls=":")
        if name in LOG_FACTORS:
            _log_axis(ax, [r[name] for r in rows])
        ax.set_xlabel(name)
        ax.set_ylabel("settling time [s]")
        ax.set_ylim(0, top * 1.03)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8, loc="lower left", framealpha=0.8)
    fig.suptitle("settling time per factor (x at the top: not converged or failed)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def convergence_region(rows: Sequence[dict[str, Any]], spec: SweepSpec, path: Path) -> Path | None:
    if not all(n in spec.factors and spec.factors[n].kind != "value"
               for n in ("start_distance", "start_heading")):
        return None
    plt = _plt()
    laws = [law for law in spec.laws if any(r["law"] == law for r in rows)]
    fig, axes = plt.subplots(1, len(laws), figsize=(4.6 * len(laws), 4.3), squeeze=False)
    signed = "start_side" in spec.factors

    def distance(r: dict[str, Any]) -> float:
        # left of the line > 0 when the side varies too
        side = -1.0 if signed and r.get("start_side") == "right" else 1.0
        return side * r["start_distance"]

    style = {"converged": ("tab:green", "o"), "reversed": ("tab:blue", "^"),
             "not_converged": ("tab:red", "x"), "failed": ("black", "s")}
    for ax, law in zip(axes.flat, laws):
        group = [r for r in rows if r["law"] == law]
        for verdict, (color, marker) in style.items():
            sel = [r for r in group if r["verdict"] == verdict]
            if sel:
                ax.scatter([distance(r) for r in sel], [r["start_heading"] for r in sel],
                           s=10, color=color, marker=marker, alpha=0.7,
                           label=f"{verdict.replace('_', ' ')} ({len(sel)})")
        ax.set_title(law, fontsize=10)
        ax.set_xlabel("start distance from the line [m]"
                      + (" (left > 0, right < 0)" if signed else ""))
        ax.set_ylabel("start heading vs the line [rad]")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    fig.suptitle("convergence region", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def histograms(rows: Sequence[dict[str, Any]], spec: SweepSpec, path: Path) -> Path | None:
    from .summary import paired

    plt = _plt()
    laws = [law for law in spec.laws if any(r["law"] == law for r in rows)]
    pair = paired(rows, "adaptive", "nonadaptive")
    fig, axes = plt.subplots(1, 2 if pair else 1, figsize=(10 if pair else 5.5, 3.6),
                             squeeze=False)
    ax = axes.flat[0]
    bins = np.linspace(0, spec.duration, 31)
    for law in laws:
        t = [r["settling_time_s"] for r in rows if r["law"] == law and r["verdict"] == "converged"]
        ax.hist(t, bins=bins, histtype="step", lw=1.5, color=COLORS.get(law),
                label=f"{law} ({len(t)})")
    ax.set_xlabel("settling time [s] (converged runs)")
    ax.set_ylabel("runs")
    ax.legend(fontsize=8)
    if pair:
        groups = {law: {r["seed"]: r for r in rows if r["law"] == law}
                  for law in ("adaptive", "nonadaptive")}
        ada, non = groups["adaptive"], groups["nonadaptive"]
        ratios = [ada[s]["settling_time_s"] / non[s]["settling_time_s"]
                  for s in set(ada) & set(non)
                  if ada[s]["verdict"] == "converged" and non[s]["verdict"] == "converged"
                  and non[s]["settling_time_s"] > 0 and ada[s]["settling_time_s"] > 0]
        # (a run settled from its first sample, t = 0, has no ratio on a log axis)
        ax = axes.flat[1]
        if ratios:
            ax.hist(np.log2(ratios), bins=30, color="tab:purple", alpha=0.8)
            ax.axvline(0.0, color="k", lw=0.8)
            ax.axvline(float(np.log2(np.median(ratios))), color="tab:red", lw=1.2, ls="--",
                       label=f"median {np.median(ratios):.3g}")
            ax.legend(fontsize=8)
        ax.set_xlabel("log2(t_adaptive / t_nonadaptive), same seed, both settled")
        ax.set_ylabel("seeds")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw_all(rows: Sequence[dict[str, Any]], spec: SweepSpec, folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    made = {}
    for name, draw in (("settling_vs_factors", settling_vs_factors),
                       ("convergence_region", convergence_region), ("histograms", histograms)):
        path = draw(rows, spec, folder / f"{name}.png") if rows else None
        if path is not None:
            made[name] = path
    return made
