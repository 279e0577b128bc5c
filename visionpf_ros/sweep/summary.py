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
summary.md of a sweep.

Convergence per law, settling-time percentiles, the paired comparison, convergence by
factor, and the worst seeds with the command that replays each.
"""
from __future__ import annotations

import math
import shlex
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from visionpf_ros.core.run_metrics import SETTLING_TOLERANCE

from .spec import LAWS, SweepSpec

PAIRS = (("adaptive", "nonadaptive"), ("adaptive", "exact"), ("nonadaptive", "exact"))
WORST = 5


def _settle(row: dict[str, Any]) -> float:
    """Settling time, +inf when not settled, NaN when the run failed."""
    if row.get("verdict") == "failed":
        return math.nan
    value = row.get("settling_time_s", math.nan)
    return math.inf if value is None or not math.isfinite(value) else float(value)


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k / n."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _fmt(value: float, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if math.isinf(value):
        return "never"
    return f"{value:.{digits}g}"


def by_law(rows: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        out.setdefault(row["law"], []).append(row)
    return out


def law_table(rows: Sequence[dict[str, Any]], laws: Sequence[str]) -> list[str]:
    groups = by_law(rows)
    lines = ["| law | runs | converged | rate (95 % CI) | reversed | not converged (line never "
             "seen) | failed | settling p10 / p50 / p90 [s] | IAE rho median [s] | "
             "peak torque median [N m] |",
             "|---|---:|---:|---|---:|---:|---:|---|---:|---:|"]
    for law in laws:
        group = groups.get(law, [])
        n = len(group)
        ok = [r for r in group if r["verdict"] == "converged"]
        failed = sum(r["verdict"] == "failed" for r in group)
        lo, hi = wilson(len(ok), n)
        t = np.asarray([r["settling_time_s"] for r in ok], dtype=float)
        pct = " / ".join(_fmt(float(np.percentile(t, q))) for q in (10, 50, 90)) \
            if t.size else "n/a"
        iae = [r["iae_rho_s"] for r in group if r["verdict"] != "failed"]
        peak = [r["peak_torque_nm"] for r in group if r["verdict"] != "failed"]
        rate = f"{100 * len(ok) / n:.1f} % ({100 * lo:.1f}-{100 * hi:.1f})" if n else "n/a"
        blind = sum(r["verdict"] == "not_converged" and not r.get("line_frames") for r in group)
        rev = sum(r["verdict"] == "reversed" for r in group)
        lines.append(f"| {law} | {n} | {len(ok)} | {rate} | {rev} | "
                     f"{n - len(ok) - rev - failed} ({blind}) | {failed} "
                     f"| {pct} | {_fmt(float(np.median(iae))) if iae else 'n/a'} "
                     f"| {_fmt(float(np.median(peak))) if peak else 'n/a'} |")
    return lines


def paired(rows: Sequence[dict[str, Any]], a: str, b: str) -> dict[str, Any] | None:
    """
    Compare two laws on the seeds run with both (neither failed).

    How often ``a`` settles first, and the median ratio t_a / t_b over the seeds where both
    settled.
    """
    groups = by_law(rows)
    if a not in groups or b not in groups:
        return None
    ta = {r["seed"]: _settle(r) for r in groups[a]}
    tb = {r["seed"]: _settle(r) for r in groups[b]}
    seeds = sorted(s for s in set(ta) & set(tb) if not (math.isnan(ta[s]) or math.isnan(tb[s])))
    if not seeds:
        return None
    faster = sum(ta[s] < tb[s] for s in seeds)
    slower = sum(ta[s] > tb[s] for s in seeds)
    both = [s for s in seeds if math.isfinite(ta[s]) and math.isfinite(tb[s])]
    ratios = np.asarray([ta[s] / tb[s] for s in both if tb[s] > 0], dtype=float)
    return {"a": a, "b": b, "seeds": len(seeds), "faster": faster, "slower": slower,
            "ties": len(seeds) - faster - slower, "both_settled": len(both),
            "only_a": sum(math.isfinite(ta[s]) and not math.isfinite(tb[s]) for s in seeds),
            "only_b": sum(math.isfinite(tb[s]) and not math.isfinite(ta[s]) for s in seeds),
            "median_ratio": float(np.median(ratios)) if ratios.size else math.nan,
            "ratio_p25": float(np.percentile(ratios, 25)) if ratios.size else math.nan,
            "ratio_p75": float(np.percentile(ratios, 75)) if ratios.size else math.nan}


def paired_sentence(p: dict[str, Any]) -> str:
    return (f"**{p['a']} settles faster than {p['b']} in {100 * p['faster'] / p['seeds']:.1f} % "
            f"of seeds** ({p['faster']} of {p['seeds']}; slower in {p['slower']}, tied in "
            f"{p['ties']}); over the {p['both_settled']} seeds where both settled, the median "
            f"ratio t_{p['a']} / t_{p['b']} is **{_fmt(p['median_ratio'])}** (quartiles "
            f"{_fmt(p['ratio_p25'])}-{_fmt(p['ratio_p75'])}). Only {p['a']} settled in "
            f"{p['only_a']} seeds, only {p['b']} in {p['only_b']}.")


def factor_table(rows: Sequence[dict[str, Any]], spec: SweepSpec, bins: int = 4) -> list[str]:
    """Convergence rate per law in quantile bins of each numeric factor that varies."""
    laws = [law for law in spec.laws if any(r["law"] == law for r in rows)]
    lines = []
    for name, dist in spec.factors.items():
        if dist.kind == "value":
            continue
        values = [r.get(name) for r in rows]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            labels = sorted({str(v) for v in values})
            edges = None
        else:
            data = np.asarray(values, dtype=float)
            edges = np.unique(np.quantile(data, np.linspace(0, 1, bins + 1)))
            labels = [f"{edges[i]:.3g}-{edges[i + 1]:.3g}" for i in range(len(edges) - 1)]
        if not lines:
            lines = ["| factor | bin | " + " | ".join(f"{law} converged" for law in laws) + " |",
                     "|---|---|" + "---:|" * len(laws)]
        for i, label in enumerate(labels):
            cells = []
            for law in laws:
                group = [r for r in rows
                         if r["law"] == law and _in_bin(r.get(name), i, edges, labels)]
                ok = sum(r["verdict"] == "converged" for r in group)
                cells.append(f"{100 * ok / len(group):.0f} % of {len(group)}" if group else "-")
            lines.append(f"| {name if i == 0 else ''} | {label} | " + " | ".join(cells) + " |")
    return lines


def _in_bin(value: Any, i: int, edges: Any, labels: Sequence[str]) -> bool:
    if edges is None:
        return str(value) == labels[i]
    last = i == len(edges) - 2
    return edges[i] <= value < edges[i + 1] or (last and value == edges[-1])


def worst_runs(rows: Sequence[dict[str, Any]], law: str, count: int = WORST) -> list[dict]:
    """Failed first, then not converged (largest final |rho|), then the slowest to settle."""
    group = [r for r in rows if r["law"] == law]

    def badness(r: dict[str, Any]) -> tuple:
        rank = {"failed": 0, "not_converged": 1, "reversed": 2}.get(r["verdict"], 3)
        final = abs(r.get("final_rho") or 0.0) if rank == 1 else 0.0
        final = final if math.isfinite(final) else math.inf
        return (rank, -final, -(r.get("settling_time_s") or 0.0), r["seed"])

    return sorted(group, key=badness)[:count]


def replay_command(row: dict[str, Any], output: Path) -> str:
    """
    Return the command that replays a run: from the results folder, which holds the spec.

    The folder's spec.yaml is the sweep as run (the sweep file may have changed since).
    """
    target = output / "replay" / row["run_id"]
    return (f"./run.sh sweep replay {shlex.quote(str(output))} --seed {row['seed']} --law "
            f"{row['law']} --output {shlex.quote(str(target))}")


def write_summary(rows: Sequence[dict[str, Any]], spec: SweepSpec, output: Path,
                  figures: dict[str, Path], wall_time: float | None = None,
                  engine: str = "") -> str:
    rows = sorted(rows, key=lambda r: (r["seed"], r["law"]))
    laws = [law for law in spec.laws if any(r["law"] == law for r in rows)]
    expected = spec.total_runs
    lines = [f"# Sweep `{spec.name}`", "",
             f"{len(rows)} of {expected} runs ({spec.runs} seeds {spec.seed}.."
             f"{spec.seed + spec.runs - 1}"
             f", {'paired: every seed with every law' if spec.paired else 'one law per seed'}), "
             f"{spec.duration:g} sim s each, `{spec.fidelity}` fidelity"
             + (f", {wall_time:.0f} s wall" if wall_time is not None else "")
             + (f" on {engine}" if engine else "") + ".", "",
             "| factor | distribution |", "|---|---|"]
    for name, dist in spec.factors.items():
        lines.append(f"| `{name}` | {dist.describe()} |")
    if not spec.factors:
        lines.append("| (none) | the parameter file's scenario |")
    lines += ["", "Laws: " + "; ".join(f"`{law}` = {LAWS[law].label}" for law in spec.laws)
              + ". Everything else is the parameter file's (config/paper.yaml by default).", "",
              "## Convergence per law", ""]
    lines += law_table(rows, laws)
    curved = any((r.get("heading_band_rad") or 0.0) > SETTLING_TOLERANCE for r in rows)
    band = ("|rho| below 0.05 and |theta| below pi/2 (the curve criterion of docs/sweep.md: "
            "on the tape, travelling along it; the 0.05 rad heading band breaks in every "
            "bend's transient)" if curved else "|rho| and |theta| below 0.05")
    lines += ["", f"Converged: {band} (ground truth) from the settling time "
              "to the end of the run. Reversed: settled onto the line but travelling it the "
              "other way (theta -> pi: the detector takes the direction the camera first "
              "faces as the direction of travel). Line never seen: the features the controller "
              "reads (line_features, or curve_features on curves) held no line "
              "in any frame (the start is out of the camera's view, so the robot never moves). "
              "Failed: an "
              "exception, a wall timeout or NaN (see the `error` column of runs.csv).", ""]
    pairs = [p for p in (paired(rows, a, b) for a, b in PAIRS) if p is not None]
    if pairs:
        lines += ["## Paired comparison (the same seed with each law)", ""]
        lines += [f"- {paired_sentence(p)}" for p in pairs]
        lines.append("")
    table = factor_table(rows, spec)
    if table:
        lines += ["## Convergence by factor (quartile bins)", ""] + table + [""]
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{name}]({path.relative_to(output) if path.is_relative_to(output) else path})"
                  for name, path in figures.items()]
        lines.append("")
    lines += ["## Worst seeds", "",
              "Each command replays the run with the ROS nodes in lockstep and records its bag "
              "(figures 4-7 and metrics from the bag).", ""]
    for law in laws:
        lines.append(f"**{law}**")
        lines.append("")
        for row in worst_runs(rows, law):
            what = row["verdict"].replace("_", " ")
            if row["verdict"] == "converged":
                what = f"settled at {_fmt(row['settling_time_s'])} s"
            elif row["verdict"] == "reversed":
                what = ("reversed (on the line the wrong way from "
                        f"{_fmt(row['reversed_settling_s'])} s)")
            elif row["verdict"] == "failed":
                what = f"failed: {row.get('error', '')}"
            else:
                what = f"not converged (final rho {_fmt(row.get('final_rho', math.nan))})"
            factors = ", ".join(
                f"{k} {_fmt(row[k]) if isinstance(row.get(k), float) else row.get(k)}"
                for k in spec.factors if k in row)
            lines.append(f"- seed {row['seed']}: {what}; {factors}  ")
            lines.append(f"  `{replay_command(row, output)}`")
        lines.append("")
    text = "\n".join(lines)
    (output / "summary.md").write_text(text, encoding="utf-8")
    return text
