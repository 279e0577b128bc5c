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
BagWriter chunking: throughput, memory and what a SIGKILL loses, source trees side by side.

Compares two ways of cutting chunks (issue 27: the writer used to cut them itself with the
library's size trigger off, ``chunk_size=2**62``; now the ``mcap`` library cuts them at
``chunk_size`` and the writer only at ``flush_period``)::

    git archive <old-rev> visionpf_ros | tar -x -C /tmp/old
    .venv/bin/python bench/bench_bag_chunking.py --trees /tmp/old .

Each case runs in its own process, the trees alternating, ``--repeat`` times; the tables give
medians. On a loaded machine wall-clock rates swing by 2x between runs: compare the CPU time.

1. throughput: N messages written as fast as possible, then close(); msgs/s, MB/s, CPU time
   per message (both threads), peak RSS above the RSS before the writer was opened (the queue
   holds what the thread has not written yet), chunks in the file, mean uncompressed size;
2. crash: 180 msgs/s (the paper system's mix: a 640x480 image at 10 Hz, 170 small messages)
   stamped with the wall clock, SIGKILL after 2-4 s; what reads back, the seconds lost before
   the kill, and whether ``recover_bag`` keeps every message that read back.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[1]


def _payloads() -> dict[str, tuple[str, list[bytes]]]:
    """bench_recorder's payloads; call it after visionpf_ros came from the tree under test."""
    import bench_recorder  # noqa: PLC0415 - it puts this repo first on sys.path

    payloads = bench_recorder.payloads()
    return {"small": payloads["torques 2xf64"], "image": payloads["image 640x480 mono8"]}


def _status_mb(field: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024.0  # kB
    return float("nan")


def _reset_peak_rss() -> float:
    """Forget the peak RSS so far (Linux >= 4.0); return the RSS now [MB]."""
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    return _status_mb("VmRSS")


def child_throughput(bag: str, label: str, compression: str, n: int, chunk_size: int) -> None:
    from mcap.reader import make_reader
    from visionpf_ros.recording import BagWriter, scan_bag

    type_name, variants = _payloads()[label]
    before = _reset_peak_rss()  # the payloads' numpy temporaries do not count
    writer = BagWriter(bag, compression=compression, chunk_size=chunk_size)
    writer.add_topic("/t", type_name)
    t0, cpu0 = time.perf_counter(), time.process_time()
    for i in range(n):
        writer.write("/t", variants[i % len(variants)], i)
    writer.close()
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    assert scan_bag(bag).counts == {"/t": n}
    with open(writer.mcap_path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    print(json.dumps({
        "msgs_s": n / elapsed, "mb_s": n * len(variants[0]) / elapsed / 1e6,
        "cpu_us": 1e6 * cpu / n,
        "rss_growth_mb": _status_mb("VmHWM") - before, "chunks": len(chunks),
        "mean_chunk_kb": sum(c.uncompressed_size for c in chunks) / len(chunks) / 1024}))


def child_crash(bag: str) -> None:
    """Write the paper system's mix at 180 msgs/s until killed."""
    from visionpf_ros.recording import BagWriter

    payloads = _payloads()
    writer = BagWriter(bag, compression="zstd", flush_period=1.0)
    writer.add_topic("/image", payloads["image"][0])
    writer.add_topic("/small", payloads["small"][0])
    print("started", flush=True)
    k = 0
    t0 = time.monotonic()
    while True:
        topic = "/image" if k % 18 == 0 else "/small"
        writer.write(topic, payloads["image" if topic == "/image" else "small"][1][k % 4],
                     time.time_ns())
        k += 1
        time.sleep(max(0.0, t0 + k / 180.0 - time.monotonic()))


def _child(tree: str, args: list[str]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([tree, os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, __file__, "--trees", tree, *args], env=env,
                            stdout=subprocess.PIPE, text=True)


def bench_throughput(tmp: Path, trees: list[str], quick: bool, repeat: int) -> None:
    print(f"{'tree':14s} {'payload':7s} {'compr':5s} {'chunk':>6s} {'msgs':>6s} {'msgs/s':>7s} "
          f"{'MB/s':>6s} {'CPU us/msg':>10s} {'RSS+ MB':>7s} {'chunks':>6s} {'KiB/chunk':>9s}")
    cases = [("small", "zstd", 1 << 20, 5_000 if quick else 50_000),
             ("image", "zstd", 1 << 20, 40 if quick else 300),
             ("image", "lz4", 1 << 20, 40 if quick else 300),
             ("image", "zstd", 64 << 10, 40 if quick else 300)]
    for k, (label, compression, chunk, n) in enumerate(cases):
        runs: dict[str, list[dict[str, float]]] = {tree: [] for tree in trees}
        for r in range(repeat):
            for tree in trees:
                bag = tmp / f"t{k}_{r}_{len(runs[tree])}_{trees.index(tree)}"
                out = _child(tree, ["--child-throughput", str(bag), label, compression, str(n),
                                    str(chunk)]).communicate(timeout=600)[0]
                runs[tree].append(json.loads(out.strip().splitlines()[-1]))
        for tree in trees:
            m = {key: statistics.median(run[key] for run in runs[tree]) for key in runs[tree][0]}
            print(f"{Path(tree).name[:14]:14s} {label:7s} {compression:5s} {chunk >> 10:5d}K "
                  f"{n:6d} {m['msgs_s']:7.0f} {m['mb_s']:6.1f} {m['cpu_us']:10.0f} "
                  f"{m['rss_growth_mb']:7.1f} {m['chunks']:6.0f} {m['mean_chunk_kb']:9.0f}")


def bench_crash(tmp: Path, trees: list[str], runs: int) -> None:
    from visionpf_ros.recording import recover_bag, scan_bag

    print(f"\n{'tree':14s} {'run':>3s} {'killed after s':>14s} {'readable':>8s} {'lost s':>6s} "
          f"{'after repair':>12s}")
    rng = random.Random(27)
    for k in range(runs):
        delay = rng.uniform(2.0, 4.0)
        for tree in trees:
            _crash_once(tmp / f"crash{k}_{trees.index(tree)}", tree, k, delay, recover_bag,
                        scan_bag)


def _crash_once(bag: Path, tree: str, k: int, delay: float, recover_bag: Any,
                scan_bag: Any) -> None:
    proc = _child(tree, ["--child-crash", str(bag)])
    assert proc.stdout is not None and proc.stdout.readline().strip() == "started"
    t_start = time.time_ns()
    time.sleep(delay)
    t_kill = time.time_ns()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    scan = scan_bag(bag)
    readable = scan.message_count
    lost_s = (t_kill - (scan.end_ns or t_start)) / 1e9
    repaired = recover_bag(bag).message_count
    print(f"{Path(tree).name[:14]:14s} {k:3d} {(t_kill - t_start) / 1e9:14.2f} {readable:8d} "
          f"{lost_s:6.2f} {repaired:12d}{'' if repaired == readable else '  LOST BY REPAIR'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trees", nargs="+", default=[str(REPO_ROOT)],
                        help="source trees whose visionpf_ros is measured (default: this one)")
    parser.add_argument("--quick", action="store_true", help="fewer messages, fewer kills")
    parser.add_argument("--repeat", type=int, default=3, help="runs per tree and case")
    parser.add_argument("--child-throughput", nargs=5, help=argparse.SUPPRESS)
    parser.add_argument("--child-crash", help=argparse.SUPPRESS)
    global OPTS
    OPTS = parser.parse_args()
    OPTS.trees = [str(Path(t).resolve()) for t in OPTS.trees]
    sys.path.insert(0, OPTS.trees[-1])
    import visionpf_ros  # first from the tree under test, whatever is imported later
    assert Path(visionpf_ros.__file__).resolve().is_relative_to(OPTS.trees[-1]), OPTS.trees
    if OPTS.child_throughput:
        bag, label, compression, n, chunk = OPTS.child_throughput
        return child_throughput(bag, label, compression, int(n), int(chunk))
    if OPTS.child_crash:
        return child_crash(OPTS.child_crash)
    print(f"== BagWriter chunking: {', '.join(OPTS.trees)} ==")
    with tempfile.TemporaryDirectory(prefix="bench_chunking_") as tmp:
        bench_throughput(Path(tmp), OPTS.trees, OPTS.quick, 1 if OPTS.quick else OPTS.repeat)
        bench_crash(Path(tmp), OPTS.trees, 2 if OPTS.quick else 5)


OPTS: Any = None

if __name__ == "__main__":
    main()
