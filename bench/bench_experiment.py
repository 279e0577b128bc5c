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
Speed of the experiment's lockstep loop (whole ROS system in one process).

Side by side: recording camera images or not. Prints sim/wall ratio and bag size per variant.

    ./run.sh python bench/bench_experiment.py [--duration 10] [--case adaptive]

End to end, before/after: ``--trees BASE_DIR .`` runs the whole ``python -m
visionpf_ros.experiment`` (all cases, figures, metrics) from each source tree in turn,
alternating the trees ``--repeat`` times so that both see the same machine load, and prints
each run's wall time, CPU time and load average, then the medians per tree (with images, and
``--no-images`` too unless ``--images-only``). A tree is a checkout, e.g. ``git worktree add``
or ``git archive <commit> | tar -x -C DIR``.

    ./run.sh python bench/bench_experiment.py --trees /tmp/base . --repeat 3 --duration 30

The figures step alone, before/after: ``--read RESULTS_DIR --trees BASE_DIR .`` reads the bags
of an experiment's results folder (``load_run``, what metrics and figures read) and draws
figures 4-7 from them, with each tree's code in a child process, alternated; it prints the
medians of the reading and of the drawing.

    ./run.sh python bench/bench_experiment.py --read /tmp/run --trees /tmp/base . --repeat 5
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from visionpf_ros.experiment import run as experiment  # noqa: E402
from visionpf_ros.bringup import params as paramfile  # noqa: E402
from visionpf_ros.bringup.domains import claim_ros_domain  # noqa: E402
from visionpf_ros.bringup.system import default_params_file  # noqa: E402


def children_cpu() -> float:
    """Return the CPU seconds (user + system) of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_tree(tree: Path, duration: float, images: bool, out: Path) -> tuple[float, float, str]:
    """Run the whole experiment from ``tree``; return wall [s], CPU [s], the load before."""
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    env = dict(os.environ, PYTHONPATH=f"{tree}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    cmd = [sys.executable, "-m", "visionpf_ros.experiment", "--duration", f"{duration:g}",
           "--no-progress", "--output", str(out)] + ([] if images else ["--no-images"])
    cpu, start = children_cpu(), time.perf_counter()
    subprocess.run(cmd, cwd=tree, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start, children_cpu() - cpu, load


READ_CHILD = r"""
import sys, tempfile, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot  # imported before the clock starts: the same in every tree
from visionpf_ros.experiment.bagdata import load_run
from visionpf_ros.experiment.plots import plot_all
bags = sorted(p for p in (Path(sys.argv[2]) / "bags").iterdir() if p.is_dir())
start = time.perf_counter()
runs = [load_run(bag) for bag in bags]
read = time.perf_counter() - start
with tempfile.TemporaryDirectory() as tmp:
    start = time.perf_counter()
    plot_all(runs, Path(tmp))
    draw = time.perf_counter() - start
print(len(bags), read, draw)
"""


def compare_reading(results: Path, trees: list[Path], repeat: int) -> int:
    """Alternate reading the bags of ``results`` and drawing the figures, per tree."""
    print(f"figures step on {results}, trees alternated {repeat} times, "
          f"load average {os.getloadavg()[0]:.1f} at start")
    times: dict[str, list[tuple[float, float]]] = {}
    for _ in range(repeat):
        for tree in trees:
            out = subprocess.run([sys.executable, "-c", READ_CHILD, str(tree), str(results)],
                                 cwd=tree, check=True, capture_output=True, text=True).stdout
            count, read, draw = out.split()
            times.setdefault(str(tree), []).append((float(read), float(draw)))
    print(f"{'tree':<28}{'read [s]':>10}{'figures [s]':>13}  (medians, {count} bags)")
    for tree, values in times.items():
        print(f"{tree[-28:]:<28}{statistics.median(v[0] for v in values):>10.2f}"
              f"{statistics.median(v[1] for v in values):>13.2f}")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0


def compare_trees(trees: list[Path], duration: float, repeat: int, images_only: bool) -> int:
    """Alternate whole experiment runs from each tree; print every run and the medians."""
    print(f"whole experiment, {duration:g} sim s per case, trees alternated {repeat} times")
    print(f"{'tree':<28}{'images':>7}{'wall [s]':>10}{'CPU [s]':>9}  load average before")
    walls: dict[tuple[str, bool], list[float]] = {}
    cpus: dict[tuple[str, bool], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(repeat):
            for images in (True,) if images_only else (True, False):
                for i, tree in enumerate(trees):
                    out = Path(tmp) / f"run{rep}_{i}_{int(images)}"
                    wall, cpu, load = run_tree(tree, duration, images, out)
                    key = (str(tree), images)
                    walls.setdefault(key, []).append(wall)
                    cpus.setdefault(key, []).append(cpu)
                    print(f"{str(tree)[-28:]:<28}{'on' if images else 'off':>7}{wall:>10.1f}"
                          f"{cpu:>9.1f}  {load}", flush=True)
    print("medians")
    for (tree, images), values in walls.items():
        print(f"{tree[-28:]:<28}{'on' if images else 'off':>7}"
              f"{statistics.median(values):>10.1f}{statistics.median(cpus[tree, images]):>9.1f}")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--case", choices=list(experiment.CASES), default="adaptive")
    parser.add_argument("--trees", type=Path, nargs="+", default=None, metavar="DIR",
                        help="compare whole experiment runs from these source trees")
    parser.add_argument("--repeat", type=int, default=3, help="alternations with --trees")
    parser.add_argument("--images-only", action="store_true", help="with --trees: no "
                        "--no-images runs")
    parser.add_argument("--read", type=Path, default=None, metavar="RESULTS_DIR",
                        help="with --trees: time reading this experiment's bags and drawing "
                             "its figures")
    opts = parser.parse_args()
    if opts.read and opts.trees:
        return compare_reading(opts.read.resolve(), [t.resolve() for t in opts.trees],
                               opts.repeat)
    if opts.trees:
        return compare_trees([t.resolve() for t in opts.trees], opts.duration, opts.repeat,
                             opts.images_only)
    base = paramfile.load_parameter_file(default_params_file())
    case = experiment.CASES[opts.case]
    print(f"case {case.name}, {opts.duration:g} sim s per variant")
    print(f"{'variant':<16}{'wall [s]':>10}{'sim/wall':>10}{'bag [MB]':>10}")
    # a private domain: other sessions' systems in domain 0 would be heard
    domain, _lock = (None, None) if "ROS_DOMAIN_ID" in os.environ else claim_ros_domain()
    with tempfile.TemporaryDirectory() as tmp:
        for variant, images in (("with images", True), ("without images", False)):
            out = Path(tmp) / variant.replace(" ", "_")
            progress = experiment.Progress(opts.duration, enabled=False)
            r = experiment.run_case(case, base, out, opts.duration, 0, None, progress, 0.0,
                                    wall_timeout=30 + 20 * opts.duration, record_images=images,
                                    domain_id=domain)
            size = sum(p.stat().st_size for p in r.bag_dir.iterdir()) / 1e6
            ratio = r.sim_time / r.wall_time
            print(f"{variant:<16}{r.wall_time:>10.2f}{ratio:>10.2f}{size:>10.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
