#!/usr/bin/env python3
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
Closed-loop table of the example worlds (docs/worlds.md, "How the robot does in each world").

For every world x mount x v_d of the table file (config/worlds_table.yaml) one
``./run.sh experiment --world ... --vd ... --cases ...`` (the ROS nodes in lockstep sim time,
the default detector unless the mount's parameter file says otherwise), then the track metrics
of each case's metrics.csv (and track_metrics.csv: whether the lap or the tape was done) in
table.md and table.csv of the output folder. Cases already run (their metrics.csv) are kept.

    ./run.sh python bench/worlds_table.py config/worlds_table.yaml [--mounts downward tilted]
        [--speeds 0.5 1.0] [--worlds oval scurve] [--output results/worlds_table]
"""
from __future__ import annotations

import argparse
import csv
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sim_node.world import load_world  # noqa: E402

COLUMNS = ("world", "mount", "v_d", "duration_s", "tape_done", "cross_track_rms_cm",
           "cross_track_max_cm", "line_lost_events", "false_line_events", "end_overshoot_m")
HEADER = ("world", "mount", "v_d [m/s]", "sim s", "lap / tape done", "cross-track RMS [cm]",
          "max [cm]", "line lost", "false line", "end overshoot [m]")


def duration(table: dict, world_file: Path, v_d: float) -> float:
    """Sim seconds for one case: the tape to its end (or one lap) at v_d plus the margin."""
    world = load_world(world_file)
    path, start = world.tapes[0].path, world.robots[0]
    if path is None:
        return float(table["line_duration"])
    from visionpf_ros.core.run_metrics import first_bend

    s0 = path.nearest(start.x, start.y).s
    # the track window: from the first bend over one lap, or to the open end (and 0.5 m on)
    ahead = (first_bend(path, s0)[0] - s0 + path.length if path.closed
             else path.length - s0) + 0.5
    return min(float(table["max_duration"]), math.ceil(ahead / v_d) + float(table["start_margin"]))


def command(table: dict, config: Path, world: str, mount: str, v_d: float,
            output: Path) -> list[str]:
    """Return the experiment's command line of one case ([]: the mount has none for it)."""
    world_file = config.parent / "worlds" / f"{world}.yaml"
    kind = "line" if load_world(world_file).tapes[0].path is None else "curve"
    setup = table["mounts"][mount][kind]
    if setup is None:
        return []
    cmd = [str(REPO / "run.sh"), "experiment", "--vd", f"{v_d:g}",
           "--duration", f"{duration(table, world_file, v_d):g}", "--no-images", "--no-progress",
           "--output", str(output), "--cases", setup["case"]]
    if setup.get("world", True):
        cmd += ["--world", str(world_file)]
    if setup.get("params_file"):
        cmd += ["--params-file", str(config.parent / setup["params_file"])]
    if setup.get("cases_file"):
        cmd += ["--cases-file", str(config.parent / setup["cases_file"])]
    return cmd


def run_core(cmd: list[str], output: Path) -> None:
    """
    Run one case of ``cmd`` in core fidelity (docs/sweep.md) and write its metrics.csv.

    The experiment's parameters (its base file, world, case, lockstep timing, v_d, duration,
    seed 0) through the simulator's closed loop without ROS, about ten times cheaper; the
    metrics are the experiment's functions (``visionpf_ros.core.run_metrics``).
    """
    from visionpf_ros import plugins
    from visionpf_ros.bringup import params as paramfile
    from visionpf_ros.bringup.system_spec import SYSTEM
    from visionpf_ros.core.run_metrics import (first_bend, trace_metrics, track_window,
                                               unwrapped_arc_length)
    from visionpf_ros.experiment import metrics as table
    from visionpf_ros.experiment import run as experiment
    from visionpf_ros.experiment.track import tape_path
    from visionpf_ros.sweep.spec import node_values

    flags = [a for a in cmd if a.startswith("--")]
    opts = {k: cmd[cmd.index(k) + 1] for k in flags if k not in ("--no-images", "--no-progress")}
    world = load_world(opts["--world"]) if "--world" in opts else None
    params = Path(opts.get("--params-file") or (world.params_file if world and world.params_file
                                                else experiment.default_params_file()))
    base = paramfile.load_parameter_file(params)
    if world is not None:
        base = paramfile.merge_trees(base, {"sim_node": {"world_file": world.source}})
    cases_file = opts.get("--cases-file") or experiment.default_cases_file(params)
    case = experiment.load_cases(cases_file)[opts["--cases"]]
    tree = experiment.case_tree(base, case, output / "bags", float(opts["--duration"]), 0,
                                float(opts["--vd"]))
    sim = node_values(tree, "sim_node")
    trace = plugins.closed_loop().run(*(node_values(tree, n) for n in SYSTEM.closed_loop))
    path = tape_path(sim)
    result = trace_metrics(trace, case.name, path)
    output.mkdir(parents=True, exist_ok=True)
    if path is not None:  # the track window of run_metrics.track_errors: covered or not
        d, s = np.asarray(trace.path_d), unwrapped_arc_length(np.asarray(trace.path_s), path)
        s0 = float(s[np.flatnonzero(np.isfinite(d))[0]])
        start, _ = first_bend(path, s0)
        length = path.length if path.closed else max(path.length - start, 0.0)
        done = track_window(d, s, path, start, length)[2]
        (output / "track_metrics.csv").write_text(f"case,complete_lap\n{case.name},{done}\n",
                                                  encoding="utf-8")
    (output / "metrics.csv").write_text(table.csv_table([result]), encoding="utf-8")


def _first_row(file: Path) -> dict[str, str]:
    if not file.exists():
        return {}
    with file.open(newline="", encoding="utf-8") as handle:
        return next(csv.DictReader(handle), {})


def row(world: str, mount: str, v_d: float, output: Path) -> dict[str, str]:
    """Return one table row from a case's metrics.csv (and track_metrics.csv)."""
    metrics = _first_row(output / "metrics.csv")
    track = _first_row(output / "track_metrics.csv")
    done = {"True": "yes", "False": "no"}.get(track.get("complete_lap", ""), "line")
    done = done if metrics else "not run"
    values = {"world": world, "mount": mount, "v_d": f"{v_d:g}", "tape_done": done,
              "duration_s": f"{float(metrics['duration_s']):.0f}" if metrics else "-"}
    for key in COLUMNS[5:]:
        text = metrics.get(key, "")
        number = float(text) if text not in ("", None) else math.nan
        values[key] = "-" if math.isnan(number) else (
            f"{number:.0f}" if key.endswith("events") else f"{number:.2f}")
    return values


def main(argv: list[str] | None = None) -> int:
    """Run the missing cases, then write table.md and table.csv."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("table", type=Path, help="table file (config/worlds_table.yaml)")
    parser.add_argument("--mounts", nargs="+", default=None)
    parser.add_argument("--speeds", nargs="+", type=float, default=None)
    parser.add_argument("--worlds", nargs="+", default=None)
    parser.add_argument("--output", type=Path, default=Path("results/worlds_table"))
    parser.add_argument("--fidelity", choices=("core", "ros"), default="core",
                        help="core: the simulator's closed loop without ROS (default, about ten "
                             "times cheaper); ros: ./run.sh experiment per case")
    opts = parser.parse_args(argv)
    config = opts.table.resolve()
    table = yaml.safe_load(config.read_text(encoding="utf-8"))
    mounts = opts.mounts or list(table["mounts"])
    unknown = [m for m in mounts if m not in table["mounts"]]
    if unknown:
        parser.error(f"unknown mount(s) {unknown}; known: {list(table['mounts'])}")
    rows = []
    for v_d in opts.speeds or table["speeds"]:
        for mount in mounts:
            for world in opts.worlds or table["worlds"]:
                output = opts.output / f"{mount}_{world}_v{v_d:g}"
                cmd = command(table, config, world, mount, v_d, output)
                if cmd and not (output / "metrics.csv").exists():
                    started = time.monotonic()
                    if opts.fidelity == "core":
                        run_core(cmd, output)
                        status = "core"
                    else:
                        done = subprocess.run(cmd, capture_output=True, text=True)
                        status = f"exit {done.returncode}"
                        if done.returncode:
                            status += f" ({done.stderr.strip().splitlines()[-1:]})"
                    print(f"{mount} {world} v_d {v_d:g}: {status}, "
                          f"{time.monotonic() - started:.0f} s wall", flush=True)
                rows.append(row(world, mount, v_d, output))
    rows.sort(key=lambda r: (table["worlds"].index(r["world"]), mounts.index(r["mount"]),
                             float(r["v_d"])))
    opts.output.mkdir(parents=True, exist_ok=True)
    with (opts.output / "table.csv").open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * 2 + "---:|" * (len(HEADER) - 2)]
    lines += ["| " + " | ".join(r[k] for k in COLUMNS) + " |" for r in rows]
    (opts.output / "table.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
