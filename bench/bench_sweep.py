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
Speed of the sweep (docs/sweep.md): the two fidelities, the engine and its scaling.

1. ``ros`` fidelity: real-time factor of one run (the nodes in lockstep, no bag), from the
   first sim period to the last (loop) and including start-up (run);
2. ``core`` / ``ros`` runs per second (the same seeds, one after the other, one process);
3. CPU time of one 30 s ``core`` run (frames rendered and detected), one OpenCV thread,
   here and in a Dask worker;
4. throughput of a LocalCluster of 1 and of 2 workers (the same core runs), side by side with
   what the machine gives: the same runs in one plain process alone, then split over two
   plain processes started together (a diagnostic, not the engine). Engine efficiency =
   engine ratio / plain-process ratio;
5. engine overhead per run: tasks that do nothing, through the same engine.

    ./run.sh python bench/bench_sweep.py [--runs 8] [--duration 30] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import yaml  # noqa: E402

from visionpf_ros.bringup import params as paramfile  # noqa: E402
from visionpf_ros.sweep import cli  # noqa: E402
from visionpf_ros.sweep.engine import EngineOptions, dask_client, run_jobs  # noqa: E402
from visionpf_ros.sweep.spec import load_spec  # noqa: E402
from visionpf_ros.sweep.worker import execute, warm_up  # noqa: E402

FACTORS = {"mass_ratio": {"loguniform": [0.3, 3.0]}, "inertia_ratio": {"loguniform": [0.3, 3.0]},
           "gamma_ratio": {"loguniform": [0.3, 3.0]}, "start_side": {"choice": ["left", "right"]},
           "start_distance": {"uniform": [0.5, 3.0]},
           "start_heading": {"uniform": [-3.141592653589793, 3.141592653589793]}}


def jobs_for(folder: Path, runs: int, duration: float, laws=("adaptive",)):
    path = folder / "bench.yaml"
    path.write_text(yaml.safe_dump({"name": "bench", "runs": runs, "duration": duration,
                                    "laws": list(laws), "factors": FACTORS}), encoding="utf-8")
    return cli.build_jobs(load_spec(path))[1]


def null_run(job):
    """Do no run: a task that measures what the engine costs per task."""
    return [{"run_id": f"null{job.seed}", "seed": job.seed, "law": law} for law in job.trees]


def warm_job(job, duration: float = 1.0):
    """Return a short run of ``job``'s first law (a worker's first-use costs, unmeasured)."""
    law, tree = next(iter(job.trees.items()))
    tree = paramfile.merge_trees(tree, {"sim_node": {"duration": duration}})
    return dataclasses.replace(job, trees={law: tree})


def engine_throughput(jobs, workers: int, function=execute) -> tuple[float, float, list]:
    """Return (runs per wall s from submission to the last result, start-up [s], rows)."""
    started = time.monotonic()
    with dask_client(EngineOptions(workers=workers)) as client:
        ready = time.monotonic()
        client.run(warm_up)  # workers up, modules imported: the steady state is measured
        if function is execute:
            client.run(execute, warm_job(jobs[0]))  # and one short run in every worker
        t0 = time.monotonic()
        rows: list = []
        run_jobs(client, jobs, rows.extend, function=function)
        elapsed = time.monotonic() - t0
    return len(rows) / elapsed, ready - started, rows


def plain_child(jobs_file: str) -> None:
    """Be a plain process of the diagnostic: warm up, wait for "go" on stdin, run, report."""
    import cv2

    cv2.setNumThreads(1)
    with open(jobs_file, "rb") as f:
        jobs = pickle.load(f)
    execute(warm_job(jobs[0]))
    print("ready", flush=True)
    sys.stdin.readline()
    t0 = time.monotonic()
    for job in jobs:
        execute(job)
    print(f"done {t0!r} {time.monotonic()!r}", flush=True)


def plain_throughput(folder: Path, jobs, processes: int) -> float:
    """Return the runs per wall s of ``jobs`` split over ``processes`` plain processes."""
    children = []
    for i in range(processes):
        path = folder / f"plain{processes}_{i}.pkl"
        path.write_bytes(pickle.dumps(jobs[i::processes]))
        children.append(subprocess.Popen(
            [sys.executable, __file__, "--plain-child", str(path)], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, text=True))
    for child in children:  # every process warm before any starts
        if child.stdout.readline().strip() != "ready":
            raise RuntimeError("a plain process of the diagnostic failed to start")
    for child in children:
        child.stdin.write("go\n")
        child.stdin.flush()
    spans = []
    for child in children:
        _, t0, t1 = child.stdout.readline().split()
        spans.append((float(t0), float(t1)))
        child.wait(timeout=60)
    return len(jobs) / (max(t1 for _, t1 in spans) - min(t0 for t0, _ in spans))


def median(values) -> float:
    return sorted(values)[len(values) // 2]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8, help="core runs per scaling measurement")
    parser.add_argument("--duration", type=float, default=30.0, help="sim s per run")
    parser.add_argument("--null-tasks", type=int, default=200)
    parser.add_argument("--quick", action="store_true", help="10 s runs, 4 runs, 50 null tasks")
    parser.add_argument("--plain-child", help=argparse.SUPPRESS)
    opts = parser.parse_args()
    if opts.plain_child:
        plain_child(opts.plain_child)
        return 0
    if opts.quick:
        opts.runs, opts.duration, opts.null_tasks = 4, 10.0, 50
    import cv2

    cv2.setNumThreads(1)  # as in a worker
    with open("/proc/stat", encoding="ascii") as f:
        steal0 = [int(x) for x in f.readline().split()[1:]]
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}, {os.cpu_count()} "
          f"CPUs; {opts.duration:g} sim s per run")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        jobs = jobs_for(folder, 3, opts.duration, ("nonadaptive", "adaptive"))
        # warm-up: imports and first-use costs are not part of a run in a busy worker
        execute(dataclasses.replace(jobs[0], fidelity="core"))
        core_cpu, core_wall, ros_wall, ros_rtf, ros_loop_rtf = [], [], [], [], []
        for job in jobs:
            for row in execute(dataclasses.replace(job, fidelity="core")):
                core_cpu.append(row["cpu_time_s"])
                core_wall.append(row["wall_time_s"])
        from visionpf_ros.sweep import ros_loop

        ros_loop.run(next(iter(jobs[0].trees.values())), wall_timeout=600)  # warm-up
        for job in jobs:
            for law, tree in job.trees.items():
                t0 = time.monotonic()
                trace = ros_loop.run(tree, wall_timeout=600)
                wall = time.monotonic() - t0
                ros_wall.append(wall)
                ros_rtf.append(trace.sim_time / wall)
                ros_loop_rtf.append(trace.sim_time / trace.loop_wall_time)
        n = len(core_wall)
        print(f"1. ros fidelity real-time factor (target >= 10x): lockstep loop "
              f"{min(ros_loop_rtf):.1f}-{max(ros_loop_rtf):.1f}x (median "
              f"{median(ros_loop_rtf):.1f}x); whole run incl. start-up "
              f"{min(ros_rtf):.1f}-{max(ros_rtf):.1f}x (median {median(ros_rtf):.1f}x)")
        print(f"2. core / ros runs per second: {sum(ros_wall) / sum(core_wall):.2f} "
              f"(core {n / sum(core_wall):.3f} runs/s, ros {n / sum(ros_wall):.3f} runs/s)")
        scaling = jobs_for(folder, opts.runs, opts.duration)
        one, start1, rows1 = engine_throughput(scaling, 1)
        two, start2, _ = engine_throughput(scaling, 2)
        worker_cpu = [row["cpu_time_s"] for row in rows1]
        print(f"3. core run CPU time (target <= 1.5 s): here median {median(core_cpu):.2f} s "
              f"({min(core_cpu):.2f}-{max(core_cpu):.2f} s); in a Dask worker median "
              f"{median(worker_cpu):.2f} s ({min(worker_cpu):.2f}-{max(worker_cpu):.2f} s) "
              f"per {opts.duration:g} sim s")
        plain1 = plain_throughput(folder, scaling, 1)
        plain2 = plain_throughput(folder, scaling, 2)
        print(f"4. 2 against 1 (the same {len(scaling)} runs; target >= 1.7x): LocalCluster "
              f"{one:.3f} -> {two:.3f} runs/s = {two / one:.2f}x; plain processes (the "
              f"machine's ceiling) {plain1:.3f} -> {plain2:.3f} runs/s = {plain2 / plain1:.2f}x; "
              f"engine efficiency {two / one / (plain2 / plain1):.2f}; cluster start-up "
              f"{start1:.1f} / {start2:.1f} s")
        null_jobs = jobs_for(folder, opts.null_tasks, opts.duration)
        rate, _, _ = engine_throughput(null_jobs, 1, function=null_run)
        print(f"5. engine overhead per run (no-op tasks, 1 worker): {1000 / rate:.1f} ms, "
              "target <= 50 ms")
    with open("/proc/stat", encoding="ascii") as f:
        steal1 = [int(x) for x in f.readline().split()[1:]]
    delta = [b - a for a, b in zip(steal0, steal1)]
    print(f"during the bench: load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}, "
          f"steal {100 * delta[7] / max(sum(delta), 1):.0f} % of CPU time (/proc/stat)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
